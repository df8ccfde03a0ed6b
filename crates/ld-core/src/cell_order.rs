//! The drawing order inside one grid cell of a depth frame.
//!
//! Algorithm 1 sorts a frame's seeds by grid cell and, inside a cell, by pixel (row, column):
//! the paper's rule ([`CellOrder::Raster`]), which a watcher sees as rows being swept. The
//! default, [`CellOrder::Tour`], draws a cell's strokes as a tour instead: each next stroke
//! starts near where the pen left the last one and, other things equal, heads on in the same
//! direction — nearest neighbour from the pen's position, then 2-opt, over stroke end points,
//! with a stroke drawn end-to-start where that is shorter. A step that reads as a printer's
//! scan line (on along the row, or back to the left of the next row: the step
//! [`crate::evaluation::raster`] counts, with a row band of 1 % of the canvas diagonal either
//! way) costs extra travel ([`SCAN_LINE_WEIGHT_BANDS`]), so that where two steps are about as
//! short the tour takes the one that does not sweep rows, and its steps are no more often
//! scan-line steps than a random order's; so does the step between the strokes' centres, so
//! that attention stays where it is. The step into a run's first stroke, from the stroke drawn
//! before, is scored the same way.
//!
//! Where it happens: the tour needs the strokes' geometry, and a stroke's geometry is known
//! only once it has been grown on the canvas. So the strokes are grown exactly as before (in
//! the raster order, which decides where each stops), and the tour then reorders each run of
//! consecutive strokes of one (frame, cell) — one (frame, cell, colour) with `group_colors` —
//! of the final order. Frames, cells and the set of strokes are the raster order's; only the
//! order inside a cell changes, and some strokes are drawn reversed.
//!
//! Drawing a stroke reversed: contract 2 gives a stroke as a polyline whose point order is the
//! drawing direction; strokes grow from their seed in both directions, so neither end is the
//! "start" of the brush mark. A reversed stroke covers the same path; the renderer's curve
//! through the points treats the first and last segment slightly differently, so its two ends
//! may differ by anti-aliasing (sub-pixel) from the unreversed one.

use crate::evaluation::locality::stroke_centre_of;
use crate::evaluation::raster::is_scan_line_step;
use crate::frames::grid_cell;
use crate::orders::{Order, StrokeKey};
use crate::plan::{PlanParams, Stroke};

pub use crate::params::CellOrder;

/// Weight of a full turn-around between consecutive strokes, in stroke widths of pen-up
/// travel: continuing straight on costs nothing extra, a U-turn as much as this much travel.
pub const TURN_WEIGHT_WIDTHS: f32 = 0.5;

/// Extra cost of a scan-line step between consecutive strokes, in row bands
/// ([`scan_line_band_px`]) of pen-up travel. Steps between near strokes are short, and a short
/// step stays inside the row band more often than a long one: a tour that ignored direction
/// would make about a third of its steps scan-line steps, where a random order of the same
/// strokes makes about a quarter. Half a band of extra travel brings the tour to the random
/// order's share (within about 0.01 on portraits at N = 2,000, where the band is some 14 px).
pub const SCAN_LINE_WEIGHT_BANDS: f32 = 0.5;

/// Height of the row band of the tour's scan-line step test, as a fraction of the canvas
/// diagonal: a step stays on its row when it moves up or down by at most 1 % of the diagonal.
pub const SCAN_LINE_BAND_DIAGONAL: f64 = 0.02;

/// The row band (px) of the tour's scan-line step test on a canvas of `canvas_px` (w, h).
pub fn scan_line_band_px(canvas_px: (usize, usize)) -> f32 {
    (SCAN_LINE_BAND_DIAGONAL * (canvas_px.0 as f64).hypot(canvas_px.1 as f64)) as f32
}

/// Weight of the step between the strokes' centres (px per px of pen-up travel): a tour over
/// end points alone may chain long strokes end to end and let attention wander from one
/// centre to the next; this keeps consecutive strokes near each other as a watcher sees them.
pub const CENTRE_STEP_WEIGHT: f64 = 0.5;

/// Passes of 2-opt at most (each pass tries every segment reversal once).
const MAX_PASSES: usize = 64;

/// One stroke as the tour sees it: its end points and the unit directions of travel there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TourStroke {
    pub start: [f32; 2],
    pub end: [f32; 2],
    /// Direction of travel leaving `start` (zero for a dot).
    pub start_dir: [f32; 2],
    /// Direction of travel arriving at `end` (zero for a dot).
    pub end_dir: [f32; 2],
    /// Mean of the polyline's points (the same either way round).
    pub centre: [f32; 2],
}

fn unit(from: [f32; 2], to: [f32; 2]) -> [f32; 2] {
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let n = (dx * dx + dy * dy).sqrt();
    if n > 1e-6 {
        [dx / n, dy / n]
    } else {
        [0.0, 0.0]
    }
}

impl TourStroke {
    /// From a stroke's polyline (at least one point).
    pub fn from_points(points: &[[f32; 2]]) -> Self {
        let (Some(&first), Some(&last)) = (points.first(), points.last()) else {
            return Self {
                start: [0.0; 2],
                end: [0.0; 2],
                start_dir: [0.0; 2],
                end_dir: [0.0; 2],
                centre: [0.0; 2],
            };
        };
        let n = points.len();
        let (start_dir, end_dir) = if n >= 2 {
            (unit(first, points[1]), unit(points[n - 2], last))
        } else {
            ([0.0; 2], [0.0; 2])
        };
        let centre = stroke_centre_of(points);
        Self {
            start: first,
            end: last,
            start_dir,
            end_dir,
            centre: [centre[0] as f32, centre[1] as f32],
        }
    }

    /// The same stroke drawn the other way.
    pub fn reversed(self) -> Self {
        Self {
            start: self.end,
            end: self.start,
            start_dir: [-self.end_dir[0], -self.end_dir[1]],
            end_dir: [-self.start_dir[0], -self.start_dir[1]],
            centre: self.centre,
        }
    }

    fn oriented(self, reversed: bool) -> Self {
        if reversed { self.reversed() } else { self }
    }
}

/// Where the pen stands when a tour starts: where the stroke drawn before left it, and that
/// stroke's centre (so that the step into the tour's first stroke is scored like the others).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    pub pen: [f32; 2],
    pub centre: [f32; 2],
}

impl Entry {
    /// After drawing `s`.
    pub fn after(s: &TourStroke) -> Self {
        Self {
            pen: s.end,
            centre: s.centre,
        }
    }
}

/// One stroke of a tour: which, and whether it is drawn end-to-start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Visit {
    /// Index into the tour's stroke list.
    pub stroke: usize,
    pub reversed: bool,
}

/// The distance between two points, rounded to f32 as `f32::hypot` rounds it (computed in
/// f64 and rounded once, which is how glibc's `hypotf` computes it, without its call: the
/// tour evaluates it millions of times).
#[inline]
fn dist(a: [f32; 2], b: [f32; 2]) -> f64 {
    let (dx, dy) = (f64::from(a[0] - b[0]), f64::from(a[1] - b[1]));
    f64::from((dx * dx + dy * dy).sqrt() as f32)
}

/// Pen-up travel (px) of drawing `visits` in order, starting with the pen at `entry` (no
/// first leg without one).
pub fn travel_px(strokes: &[TourStroke], visits: &[Visit], entry: Option<[f32; 2]>) -> f64 {
    let mut pen = entry;
    let mut total = 0.0;
    for v in visits {
        let s = strokes[v.stroke].oriented(v.reversed);
        if let Some(p) = pen {
            total += dist(p, s.start);
        }
        pen = Some(s.end);
    }
    total
}

/// The part of the tour's cost of going from `a` (drawn) to `b` that depends on how the two
/// are drawn: pen-up travel plus the turn penalty. It is symmetric under reversal,
/// cost(a→b) = cost(b reversed → a reversed), which is what lets 2-opt score a segment
/// reversal's travel from its two boundary edges alone.
fn link_cost(a: &TourStroke, b: &TourStroke, turn_px: f32) -> f64 {
    let d = dist(a.end, b.start);
    let cos = a.end_dir[0] * b.start_dir[0] + a.end_dir[1] * b.start_dir[1];
    d + f64::from(turn_px * (1.0 - cos) * 0.5)
}

struct Tour<'a> {
    strokes: &'a [TourStroke],
    entry: Option<Entry>,
    turn_px: f32,
    /// Extra cost of a scan-line step (px of travel).
    scan_px: f64,
    /// Row band of the scan-line step test (px).
    row_band_px: f64,
}

impl Tour<'_> {
    fn at(&self, v: Visit) -> TourStroke {
        self.strokes[v.stroke].oriented(v.reversed)
    }

    /// Cost of the edge into `v` from the visit before it (or from the entry point).
    fn edge(&self, prev: Option<Visit>, v: Visit) -> f64 {
        match prev {
            Some(p) => {
                link_cost(&self.at(p), &self.at(v), self.turn_px)
                    + self.place_cost(p.stroke, v.stroke)
            }
            None => self.entry.map_or(0.0, |e| {
                dist(e.pen, self.at(v).start)
                    + self.place_cost_at(e.centre, self.strokes[v.stroke].centre)
            }),
        }
    }

    /// The part of a step's cost from stroke `a` to stroke `b` that looks at where the strokes
    /// are, not how they are drawn (their centres, as the evaluation does): the step between
    /// the centres and, when it is a scan-line step, the scan-line penalty. Only the latter
    /// depends on which of the two comes first.
    fn place_cost(&self, a: usize, b: usize) -> f64 {
        self.place_cost_at(self.strokes[a].centre, self.strokes[b].centre)
    }

    /// [`Self::place_cost`] of the step from centre `ca` to centre `cb`.
    fn place_cost_at(&self, ca: [f32; 2], cb: [f32; 2]) -> f64 {
        let scan = is_scan_line_step(
            [f64::from(ca[0]), f64::from(ca[1])],
            [f64::from(cb[0]), f64::from(cb[1])],
            self.row_band_px,
        );
        (if scan { self.scan_px } else { 0.0 }) + CENTRE_STEP_WEIGHT * dist(ca, cb)
    }

    /// How much the scan-line penalties of the inner steps of `visits` change when the run
    /// is drawn the other way round.
    fn turned_place_cost(&self, visits: &[Visit]) -> f64 {
        visits
            .windows(2)
            .map(|w| {
                self.place_cost(w[1].stroke, w[0].stroke)
                    - self.place_cost(w[0].stroke, w[1].stroke)
            })
            .sum()
    }

    fn cost(&self, visits: &[Visit]) -> f64 {
        let mut prev = None;
        let mut total = 0.0;
        for &v in visits {
            total += self.edge(prev, v);
            prev = Some(v);
        }
        total
    }

    /// Greedy: from the pen, always the nearest stroke end (either end of any stroke left).
    fn nearest_neighbour(&self, first: Visit) -> Vec<Visit> {
        let n = self.strokes.len();
        let mut left: Vec<usize> = (0..n).filter(|&i| i != first.stroke).collect();
        let mut out = Vec::with_capacity(n);
        out.push(first);
        while !left.is_empty() {
            let prev = out.last().copied();
            let mut best = (f64::INFINITY, 0, false);
            for (k, &i) in left.iter().enumerate() {
                for reversed in [false, true] {
                    let c = self.edge(
                        prev,
                        Visit {
                            stroke: i,
                            reversed,
                        },
                    );
                    if c < best.0 {
                        best = (c, k, reversed);
                    }
                }
            }
            let i = left.swap_remove(best.1);
            out.push(Visit {
                stroke: i,
                reversed: best.2,
            });
        }
        out
    }

    /// How much the cost of `visits` changes when `visits[i..=j]` is reversed (and each of its
    /// strokes flipped), given `turned`, the [`Self::turned_place_cost`] of that run: the two
    /// boundary edges change, and the inner steps keep their travel but are turned round.
    fn reversal_delta(&self, visits: &[Visit], i: usize, j: usize, turned: f64) -> f64 {
        let prev = i.checked_sub(1).map(|k| visits[k]);
        let next = visits.get(j + 1).copied();
        let flip = |v: Visit| Visit {
            stroke: v.stroke,
            reversed: !v.reversed,
        };
        let (vi, vj) = (visits[i], visits[j]);
        let before = self.edge(prev, vi) + next.map_or(0.0, |x| self.edge(Some(vj), x));
        let after =
            self.edge(prev, flip(vj)) + next.map_or(0.0, |x| self.edge(Some(flip(vi)), x)) + turned;
        after - before
    }

    /// 2-opt on an open path with a fixed start: reverse `visits[i..=j]` (and flip each of its
    /// strokes) while that lowers the cost; `i == j` flips a single stroke. The turned-round
    /// place cost of `visits[i..=j]` is carried along as `j` grows.
    fn two_opt(&self, visits: &mut [Visit]) {
        let n = visits.len();
        for _ in 0..MAX_PASSES {
            let mut improved = false;
            for i in 0..n {
                let mut turned = 0.0;
                for j in i..n {
                    if j > i {
                        let (a, b) = (visits[j - 1].stroke, visits[j].stroke);
                        turned += self.place_cost(b, a) - self.place_cost(a, b);
                    }
                    if self.reversal_delta(visits, i, j, turned) < -1e-9 {
                        visits[i..=j].reverse();
                        for v in &mut visits[i..=j] {
                            v.reversed = !v.reversed;
                        }
                        turned = self.turned_place_cost(&visits[i..=j]);
                        improved = true;
                    }
                }
            }
            if !improved {
                break;
            }
        }
    }
}

/// The most strokes one tour is searched over whole. A longer run of one cell (N in the tens
/// of thousands puts hundreds of strokes in a cell) is cut into pieces of at most
/// [`TOUR_PIECE_STROKES`] that follow a Hilbert curve over the strokes' centres — each piece
/// a compact patch of the cell, next to the one before — and each piece is toured, entered
/// from where the one before left the pen: the search (quadratic in the strokes it orders)
/// then grows linearly with N. Plans of a few thousand strokes have shorter runs (at most 82
/// on the demo photo at N = 2,000) and are toured whole.
pub const MAX_TOUR_STROKES: usize = 128;

/// The most strokes of one piece of a run longer than [`MAX_TOUR_STROKES`].
pub const TOUR_PIECE_STROKES: usize = 64;

/// Cells per side of the grid the Hilbert curve of a long run's pieces walks.
const HILBERT_SIDE: u32 = 1 << 10;

/// The index along a Hilbert curve over a `HILBERT_SIDE` grid of cell (x, y).
fn hilbert_index(mut x: u32, mut y: u32) -> u64 {
    let mut d = 0u64;
    let mut s = HILBERT_SIDE / 2;
    while s > 0 {
        let rx = u32::from(x & s > 0);
        let ry = u32::from(y & s > 0);
        d += u64::from(s) * u64::from(s) * u64::from((3 * rx) ^ ry);
        if ry == 0 {
            if rx == 1 {
                x = HILBERT_SIDE - 1 - x;
                y = HILBERT_SIDE - 1 - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
        s /= 2;
    }
    d
}

/// The strokes of a long run (indices) in the order of a Hilbert curve over their centres.
fn hilbert_order(strokes: &[TourStroke]) -> Vec<usize> {
    let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for s in strokes {
        for k in 0..2 {
            lo[k] = lo[k].min(s.centre[k]);
            hi[k] = hi[k].max(s.centre[k]);
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-6);
    let cell = |v: f32, k: usize| {
        (((v - lo[k]) / span) * (HILBERT_SIDE - 1) as f32).clamp(0.0, (HILBERT_SIDE - 1) as f32)
            as u32
    };
    let mut order: Vec<(u64, usize)> = strokes
        .iter()
        .enumerate()
        .map(|(i, s)| (hilbert_index(cell(s.centre[0], 0), cell(s.centre[1], 1)), i))
        .collect();
    order.sort_unstable();
    order.into_iter().map(|(_, i)| i).collect()
}

/// The tour of one cell's strokes, given in raster order, with the pen starting at `entry`
/// (after the stroke drawn before; `None` for the first stroke of a plan). `width_px` scales
/// the turn penalty ([`TURN_WEIGHT_WIDTHS`]); `row_band_px`, the row band of the scan-line
/// step test ([`scan_line_band_px`]), scales the scan-line one ([`SCAN_LINE_WEIGHT_BANDS`]). Runs
/// longer than [`MAX_TOUR_STROKES`] are toured piece by piece ([`TOUR_PIECE_STROKES`]).
///
/// Guarantee: the tour's pen-up travel ([`travel_px`]) is never longer than the raster
/// order's (the raster order itself is returned when no tour found is shorter).
pub fn tour(
    strokes: &[TourStroke],
    entry: Option<Entry>,
    width_px: f32,
    row_band_px: f32,
) -> Vec<Visit> {
    let raster: Vec<Visit> = (0..strokes.len())
        .map(|stroke| Visit {
            stroke,
            reversed: false,
        })
        .collect();
    if strokes.len() <= MAX_TOUR_STROKES {
        return tour_whole(strokes, entry, width_px, row_band_px, raster);
    }
    let along = hilbert_order(strokes);
    let pieces = strokes.len().div_ceil(TOUR_PIECE_STROKES);
    let size = strokes.len().div_ceil(pieces);
    let mut visits = Vec::with_capacity(strokes.len());
    let mut pen = entry;
    for piece in along.chunks(size) {
        let geometry: Vec<TourStroke> = piece.iter().map(|&i| strokes[i]).collect();
        let local: Vec<Visit> = (0..piece.len())
            .map(|stroke| Visit {
                stroke,
                reversed: false,
            })
            .collect();
        for v in tour_whole(&geometry, pen, width_px, row_band_px, local) {
            pen = Some(Entry::after(&geometry[v.stroke].oriented(v.reversed)));
            visits.push(Visit {
                stroke: piece[v.stroke],
                ..v
            });
        }
    }
    let pen = entry.map(|e| e.pen);
    if travel_px(strokes, &visits, pen) <= travel_px(strokes, &raster, pen) {
        visits
    } else {
        raster
    }
}

/// [`tour`] searched over the whole of `strokes` (`raster`: their visits in raster order).
fn tour_whole(
    strokes: &[TourStroke],
    entry: Option<Entry>,
    width_px: f32,
    row_band_px: f32,
    raster: Vec<Visit>,
) -> Vec<Visit> {
    if strokes.len() < 2 && entry.is_none() {
        return raster;
    }
    let t = Tour {
        strokes,
        entry,
        turn_px: TURN_WEIGHT_WIDTHS * width_px.max(0.0),
        scan_px: f64::from(SCAN_LINE_WEIGHT_BANDS * row_band_px.max(0.0)),
        row_band_px: f64::from(row_band_px.max(0.0)),
    };
    let first = match entry {
        // From the pen: the nearest stroke end.
        Some(_) => {
            let mut best = (f64::INFINITY, raster[0]);
            for &v in &raster {
                for reversed in [false, true] {
                    let c = t.edge(None, Visit { reversed, ..v });
                    if c < best.0 {
                        best = (c, Visit { reversed, ..v });
                    }
                }
            }
            best.1
        }
        // No pen yet: where the raster order starts.
        None => raster[0],
    };
    let mut greedy = t.nearest_neighbour(first);
    t.two_opt(&mut greedy);
    let mut from_raster = raster.clone();
    t.two_opt(&mut from_raster);
    let best = if t.cost(&greedy) <= t.cost(&from_raster) {
        greedy
    } else {
        from_raster
    };
    let pen = entry.map(|e| e.pen);
    if travel_px(strokes, &best, pen) <= travel_px(strokes, &raster, pen) {
        best
    } else {
        raster
    }
}

/// `true` when `params` ask for a cell order that reorders the strokes after they are grown:
/// a tour, for the orders that keep frames and cells (layered, interleaved).
pub fn reorders(params: &PlanParams) -> bool {
    params.cell_order == CellOrder::Tour
        && matches!(params.order, Order::Layered | Order::Interleaved)
}

/// Applies the cell order of `params` to a drawing order (`order`: indices into `strokes`,
/// which are in layered order with their `keys`): each maximal run of consecutive strokes of
/// one (frame, grid cell) — and one colour, with `group_colors` — becomes a [`tour`] entered
/// from the end of the stroke before it; strokes the tour draws end-to-start get their points
/// reversed. Does nothing unless [`reorders`].
pub fn apply(
    params: &PlanParams,
    keys: &[StrokeKey],
    canvas_px: (usize, usize),
    strokes: &mut [Stroke],
    order: &mut [usize],
) {
    if !reorders(params) {
        return;
    }
    let run_keys: Vec<_> = strokes
        .iter()
        .zip(keys)
        .map(|(s, k)| {
            let (x, y) = k.seed;
            (
                s.frame,
                grid_cell(x, y, canvas_px.0, canvas_px.1, params.grid),
                // Grouped colours keep each pen's run (colour × width) whole.
                if params.group_colors {
                    (s.color, s.width_px.to_bits())
                } else {
                    (0, 0)
                },
            )
        })
        .collect();
    let run_key = |i: usize| run_keys[i];
    let row_band_px = scan_line_band_px(canvas_px);
    let mut start = 0;
    while start < order.len() {
        let key = run_key(order[start]);
        let end = start
            + order[start..]
                .iter()
                .take_while(|&&i| run_key(i) == key)
                .count();
        let entry = start
            .checked_sub(1)
            .map(|k| Entry::after(&TourStroke::from_points(&strokes[order[k]].points)));
        let run: Vec<usize> = order[start..end].to_vec();
        let geometry: Vec<TourStroke> = run
            .iter()
            .map(|&i| TourStroke::from_points(&strokes[i].points))
            .collect();
        for (slot, v) in
            order[start..end]
                .iter_mut()
                .zip(tour(&geometry, entry, params.width_px, row_band_px))
        {
            *slot = run[v.stroke];
            if v.reversed {
                strokes[run[v.stroke]].points.reverse();
            }
        }
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn seg(x0: f32, y0: f32, x1: f32, y1: f32) -> TourStroke {
        TourStroke::from_points(&[[x0, y0], [x1, y1]])
    }

    /// The pen at `p` after a dot at `p`.
    fn pen_at(p: [f32; 2]) -> Entry {
        Entry { pen: p, centre: p }
    }

    fn is_perm(v: &[Visit], n: usize) -> bool {
        let mut s: Vec<usize> = v.iter().map(|v| v.stroke).collect();
        s.sort_unstable();
        s == (0..n).collect::<Vec<_>>()
    }

    #[test]
    fn a_row_of_strokes_is_drawn_along_the_row_not_back_and_forth() {
        // Raster order visits a left column then a right column, row by row (a sweep). The
        // tour walks down one column and back up the other.
        let strokes: Vec<TourStroke> = (0..6)
            .map(|k| {
                let (col, row) = (k % 2, k / 2);
                let x = 10.0 + 40.0 * col as f32;
                let y = 10.0 + 10.0 * row as f32;
                seg(x, y, x + 8.0, y)
            })
            .collect();
        let raster: Vec<Visit> = (0..6)
            .map(|stroke| Visit {
                stroke,
                reversed: false,
            })
            .collect();
        let t = tour(&strokes, None, 6.0, 6.0);
        assert!(is_perm(&t, 6));
        let (tt, rt) = (
            travel_px(&strokes, &t, None),
            travel_px(&strokes, &raster, None),
        );
        assert!(tt < 0.5 * rt, "tour {tt} px vs raster {rt} px: {t:?}");
    }

    #[test]
    fn a_stroke_is_drawn_reversed_when_its_far_end_is_nearer() {
        // The pen comes from x = -5 and stops at x = 10; the next stroke runs from x = 50
        // back to x = 12.
        let strokes = vec![seg(0.0, 0.0, 10.0, 0.0), seg(50.0, 0.0, 12.0, 0.0)];
        let entry = Some(pen_at([-5.0, 0.0]));
        let t = tour(&strokes, entry, 6.0, 6.0);
        assert_eq!(
            t,
            vec![
                Visit {
                    stroke: 0,
                    reversed: false
                },
                Visit {
                    stroke: 1,
                    reversed: true
                }
            ]
        );
        assert!((travel_px(&strokes, &t, Some([-5.0, 0.0])) - 7.0).abs() < 1e-6);
    }

    #[test]
    fn names_round_trip_and_the_default_is_the_tour() {
        for o in CellOrder::ALL {
            assert_eq!(o.name().parse::<CellOrder>(), Ok(o));
        }
        assert!("spiral".parse::<CellOrder>().is_err());
        assert_eq!(CellOrder::default(), CellOrder::Tour);
    }

    #[test]
    fn a_grid_of_dots_is_not_swept_row_by_row() {
        // Sixteen dots 10 px apart: from the top-left dot, going on along the row and going
        // down the column are equally short. Row by row (a serpentine) makes 6 of the 15 steps
        // scan-line steps; column by column only the 3 steps across to the next column.
        let strokes: Vec<TourStroke> = (0..16)
            .map(|k| {
                let (x, y) = ((k % 4) as f32 * 10.0, (k / 4) as f32 * 10.0);
                TourStroke::from_points(&[[x, y]])
            })
            .collect();
        let t = tour(&strokes, None, 6.0, 6.0);
        assert!(is_perm(&t, 16));
        let scan_steps = t
            .windows(2)
            .filter(|w| {
                let (a, b) = (strokes[w[0].stroke].centre, strokes[w[1].stroke].centre);
                is_scan_line_step(
                    [f64::from(a[0]), f64::from(a[1])],
                    [f64::from(b[0]), f64::from(b[1])],
                    6.0,
                )
            })
            .count();
        assert!(scan_steps <= 3, "{scan_steps} scan-line steps: {t:?}");
        assert!((travel_px(&strokes, &t, None) - 150.0).abs() < 1e-3);
    }

    #[test]
    fn a_long_run_is_toured_in_pieces_and_still_beats_raster() {
        // 700 short strokes scattered over a cell, in raster order: toured piece by piece
        // along the Hilbert curve, every stroke once, far less travel than the raster order.
        let mut rng = crate::rng::Rng::new(3, 0);
        let mut strokes: Vec<TourStroke> = (0..700)
            .map(|_| {
                let (x, y) = (rng.unit_f64() as f32 * 200.0, rng.unit_f64() as f32 * 200.0);
                seg(x, y, x + 5.0, y + 2.0)
            })
            .collect();
        strokes.sort_by(|a, b| {
            a.start[1]
                .total_cmp(&b.start[1])
                .then(a.start[0].total_cmp(&b.start[0]))
        });
        let raster: Vec<Visit> = (0..strokes.len())
            .map(|stroke| Visit {
                stroke,
                reversed: false,
            })
            .collect();
        let t = tour(&strokes, Some(pen_at([0.0, 0.0])), 6.0, 6.0);
        assert!(is_perm(&t, strokes.len()));
        let (tt, rt) = (
            travel_px(&strokes, &t, Some([0.0, 0.0])),
            travel_px(&strokes, &raster, Some([0.0, 0.0])),
        );
        assert!(tt < 0.5 * rt, "tour {tt} px vs raster {rt} px");
        // The Hilbert curve visits each cell of its grid once.
        let mut seen: Vec<u64> = (0..64)
            .flat_map(|x| (0..64).map(move |y| hilbert_index(x * 16, y * 16)))
            .collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), 64 * 64);
    }

    /// The share of scan-line steps between the centres of `visits` in order (band `band_px`).
    fn scan_share(strokes: &[TourStroke], visits: &[usize], band_px: f64) -> f64 {
        let c = |i: usize| {
            [
                f64::from(strokes[i].centre[0]),
                f64::from(strokes[i].centre[1]),
            ]
        };
        let scan = visits
            .windows(2)
            .filter(|w| is_scan_line_step(c(w[0]), c(w[1]), band_px))
            .count();
        scan as f64 / (visits.len() - 1) as f64
    }

    #[test]
    fn cells_of_near_strokes_are_not_toured_more_like_scan_lines_than_a_random_order() {
        // A 512 × 512 canvas of 5 × 5 cells (102 px) as a plan at N = 2,000 fills them: in each,
        // 60 strokes of 8 to 30 px in any direction with centres in a 50 × 50 px patch, given in
        // raster order; the cells are toured one after the other, each entered from where the
        // one before left the pen. Steps between near strokes are short, and a short step stays
        // inside the row band (1 % of the diagonal either way) more often than a long one: a
        // tour that ignores direction scores about 0.32 while a random order of all the
        // strokes scores about 0.26. The tour must come within 0.03 of the random order (below
        // it is no scan line either: the steps a scan line is made of are just rarer).
        let band_px = scan_line_band_px((512, 512));
        let mut rng = crate::rng::Rng::new(11, 0);
        let mut strokes: Vec<TourStroke> = Vec::new();
        let mut order: Vec<usize> = Vec::new();
        let mut entry = None;
        for cell in 0..25 {
            let (x0, y0) = ((cell % 5) as f32 * 102.0, (cell / 5) as f32 * 102.0);
            let (px, py) = (rng.unit_f64() as f32 * 52.0, rng.unit_f64() as f32 * 52.0);
            let mut run: Vec<TourStroke> = (0..60)
                .map(|_| {
                    let x = x0 + px + rng.unit_f64() as f32 * 50.0;
                    let y = y0 + py + rng.unit_f64() as f32 * 50.0;
                    let a = rng.unit_f64() as f32 * std::f32::consts::TAU;
                    let half = 4.0 + rng.unit_f64() as f32 * 11.0;
                    let (dx, dy) = (half * a.cos(), half * a.sin());
                    seg(x - dx, y - dy, x + dx, y + dy)
                })
                .collect();
            run.sort_by(|a, b| {
                let (ca, cb) = (a.centre, b.centre);
                ca[1].total_cmp(&cb[1]).then(ca[0].total_cmp(&cb[0]))
            });
            let visits = tour(&run, entry, 6.0, band_px);
            assert!(is_perm(&visits, run.len()));
            if let Some(last) = visits.last() {
                entry = Some(Entry::after(&run[last.stroke].oriented(last.reversed)));
            }
            order.extend(visits.iter().map(|v| strokes.len() + v.stroke));
            strokes.extend(run);
        }
        let toured = scan_share(&strokes, &order, f64::from(band_px));
        let random = (0..50)
            .map(|_| {
                rng.shuffle(&mut order);
                scan_share(&strokes, &order, f64::from(band_px))
            })
            .sum::<f64>()
            / 50.0;
        assert!(
            toured <= random + 0.03,
            "tour {toured:.3} vs random {random:.3}"
        );
    }

    fn arb_cell() -> impl Strategy<Value = (Vec<TourStroke>, Option<Entry>)> {
        let stroke = (0.0f32..100.0, 0.0f32..100.0, 0.0f32..6.3, 0.0f32..40.0)
            .prop_map(|(x, y, a, len)| seg(x, y, x + len * a.cos(), y + len * a.sin()));
        (
            proptest::collection::vec(stroke, 1..40),
            proptest::option::of((0.0f32..100.0, 0.0f32..100.0).prop_map(|(x, y)| pen_at([x, y]))),
        )
    }

    proptest! {
        #[test]
        fn the_tour_never_travels_further_than_raster((strokes, entry) in arb_cell()) {
            // Raster order: by start point (row, then column), as the seeds are sorted.
            let mut strokes = strokes;
            strokes.sort_by(|a, b| a.start[1].total_cmp(&b.start[1]).then(a.start[0].total_cmp(&b.start[0])));
            let raster: Vec<Visit> = (0..strokes.len()).map(|stroke| Visit { stroke, reversed: false }).collect();
            let t = tour(&strokes, entry, 6.0, 12.0);
            prop_assert!(is_perm(&t, strokes.len()));
            let pen = entry.map(|e| e.pen);
            let (tt, rt) = (travel_px(&strokes, &t, pen), travel_px(&strokes, &raster, pen));
            prop_assert!(tt <= rt + 1e-9, "tour {} > raster {}", tt, rt);
        }

        #[test]
        fn a_reversal_is_scored_as_its_recomputed_cost((strokes, entry) in arb_cell(), i in 0usize..40, len in 0usize..40) {
            // The 2-opt scores a reversal incrementally (the boundary edges + the inner steps'
            // turned-round place costs); it must equal the cost recomputed from scratch.
            let t = Tour { strokes: &strokes, entry, turn_px: 3.0, scan_px: 40.0, row_band_px: 12.0 };
            let visits: Vec<Visit> = (0..strokes.len()).map(|stroke| Visit { stroke, reversed: stroke % 3 == 0 }).collect();
            let i = i % strokes.len();
            let j = (i + len).min(strokes.len() - 1);
            let delta = t.reversal_delta(&visits, i, j, t.turned_place_cost(&visits[i..=j]));
            let mut reversed = visits.clone();
            reversed[i..=j].reverse();
            for v in &mut reversed[i..=j] {
                v.reversed = !v.reversed;
            }
            let recomputed = t.cost(&reversed) - t.cost(&visits);
            prop_assert!((delta - recomputed).abs() < 1e-6, "{} vs {}", delta, recomputed);
        }
    }
}
