//! Which strokes must be on the paper before which ([`crate::scheduler`] asks): the painting
//! is the plan's strokes laid down in the plan's order, opaque, so where two strokes of
//! different colours cover the same pixel the later one must be drawn after the earlier one
//! has ended, whichever arms draw them. Strokes of one colour may go down in any order over
//! each other: the pixel ends up that colour either way.
//!
//! A stroke's predecessors are found pixel by pixel over the footprints the painting is
//! rendered with ([`ld_core::footprint::Footprint`]), in plan order. Each pixel keeps its top
//! run — the strokes of one colour laid over it since its colour last changed — and the run
//! beneath it. A stroke of another colour than the top run comes after every stroke of the top
//! run; one of the top run's colour joins it and comes after the run beneath (as the run's
//! other strokes do). Deeper runs are ordered through those. Only pixels a stroke covers at
//! least [`COVERAGE_MIN`] of count: an anti-aliased fringe changes the picture by less than
//! the rounding of its colour.

use ld_core::Plan;
use ld_core::footprint::Footprint;
use serde::Serialize;

/// Coverage (of 255) from which a stroke's pixel orders it against the strokes beneath.
pub const COVERAGE_MIN: u8 = 128;

/// One pixel's history: its top run of one colour, and the run beneath it.
#[derive(Debug, Clone, Default)]
struct PixelRuns {
    colour: Option<[u8; 3]>,
    top: Vec<usize>,
    beneath: Vec<usize>,
}

/// For every stroke of `plan` (indexed like `plan.strokes`), the earlier strokes that must
/// have ended before it starts, ascending: those of another colour that it covers directly
/// (see the module docs).
pub fn predecessors(plan: &Plan) -> Vec<Vec<usize>> {
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    let mut pixels: Vec<PixelRuns> = vec![PixelRuns::default(); w * h];
    let mut out = Vec::with_capacity(plan.strokes.len());
    for (j, s) in plan.strokes.iter().enumerate() {
        let fp = Footprint::of(&s.points, s.width_px, w, h);
        let mut preds: Vec<usize> = Vec::new();
        for (&p, &c) in fp.pixels.iter().zip(&fp.coverage) {
            if c < COVERAGE_MIN {
                continue;
            }
            let Some(px) = pixels.get_mut(p as usize) else {
                continue;
            };
            if px.colour == Some(s.rgb) {
                preds.extend_from_slice(&px.beneath);
                px.top.push(j);
            } else {
                preds.extend_from_slice(&px.top);
                px.beneath = std::mem::replace(&mut px.top, vec![j]);
                px.colour = Some(s.rgb);
            }
        }
        preds.sort_unstable();
        preds.dedup();
        out.push(preds);
    }
    out
}

/// How far a run's drawing keeps the plan's paint order: the strokes it lays over another
/// colour against those it covers, and the picture that comes out.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PaintOrder {
    /// Pairs of a stroke and an earlier one of another colour that it covers.
    pub covered_pairs: usize,
    /// Of those, pairs whose later stroke went down before the earlier one had ended.
    pub out_of_order: usize,
    /// Share of the painted pixels (those some stroke covers at least [`COVERAGE_MIN`] of)
    /// that end up another colour than in the plan's painting.
    pub pixels_changed: f64,
}

/// The [`PaintOrder`] of `plan` drawn at `times_s` (per stroke: when it goes down and when
/// it ends, s), with its `covers` ([`predecessors`]).
pub fn paint_order(plan: &Plan, covers: &[Vec<usize>], times_s: &[(f64, f64)]) -> PaintOrder {
    let mut out = PaintOrder::default();
    for (j, cs) in covers.iter().enumerate() {
        let Some(&(start_j, _)) = times_s.get(j) else {
            continue;
        };
        out.covered_pairs += cs.len();
        out.out_of_order += cs
            .iter()
            .filter(|&&i| {
                times_s
                    .get(i)
                    .is_some_and(|&(_, end_i)| start_j < end_i - 1e-9)
            })
            .count();
    }
    if out.out_of_order == 0 {
        return out;
    }
    // the colour each pixel ends up: strokes laid down in plan order, and by start time
    let mut by_time: Vec<usize> = (0..plan.strokes.len().min(times_s.len())).collect();
    by_time.sort_by(|&a, &b| times_s[a].0.total_cmp(&times_s[b].0).then(a.cmp(&b)));
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    let footprints: Vec<Footprint> = plan.strokes[..by_time.len()]
        .iter()
        .map(|s| Footprint::of(&s.points, s.width_px, w, h))
        .collect();
    let in_plan: Vec<usize> = (0..by_time.len()).collect();
    let (a, b) = (
        painted(plan, &footprints, &in_plan),
        painted(plan, &footprints, &by_time),
    );
    let painted_px = a.iter().filter(|c| c.is_some()).count();
    let changed = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    out.pixels_changed = if painted_px == 0 {
        0.0
    } else {
        changed as f64 / painted_px as f64
    };
    out
}

/// Each pixel's last colour with the strokes laid down in `order` (pixels they cover at
/// least [`COVERAGE_MIN`] of), over their `footprints` (indexed like `plan.strokes`).
fn painted(plan: &Plan, footprints: &[Footprint], order: &[usize]) -> Vec<Option<[u8; 3]>> {
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    let mut px = vec![None; w * h];
    for &j in order {
        let fp = &footprints[j];
        for (&q, &c) in fp.pixels.iter().zip(&fp.coverage) {
            if c >= COVERAGE_MIN
                && let Some(p) = px.get_mut(q as usize)
            {
                *p = Some(plan.strokes[j].rgb);
            }
        }
    }
    px
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{lines_plan, plan};

    /// A plan of horizontal strokes 2 px wide: (x0, x1, y, colour) on a 64 px canvas.
    fn plan_of(strokes: &[(f32, f32, f32, usize)]) -> Plan {
        let lines: Vec<_> = strokes
            .iter()
            .map(|&(x0, x1, y, color)| ([x0, y], [x1, y], color))
            .collect();
        lines_plan(&lines)
    }

    #[test]
    fn a_stroke_over_another_colour_follows_it_and_one_of_its_colour_need_not() {
        assert_ne!(plan().meta.palette[0], plan().meta.palette[1]);
        let p = plan_of(&[
            (10.0, 30.0, 10.0, 0), // 0
            (20.0, 40.0, 10.0, 1), // 1 over 0
            (35.0, 50.0, 10.0, 1), // 2 over 1 only, same colour: free
            (10.0, 30.0, 40.0, 1), // 3 elsewhere
            (12.0, 14.0, 10.0, 0), // 4 over 0 only: same colour, nothing beneath
            (25.0, 27.0, 10.0, 0), // 5 over 1 (over 0)
        ]);
        let preds = predecessors(&p);
        assert_eq!(preds[0], Vec::<usize>::new());
        assert_eq!(preds[1], vec![0]);
        assert_eq!(preds[2], Vec::<usize>::new());
        assert_eq!(preds[3], Vec::<usize>::new());
        assert_eq!(preds[4], Vec::<usize>::new());
        assert_eq!(preds[5], vec![1]);
    }

    #[test]
    fn a_stroke_joining_a_run_follows_the_run_beneath_it() {
        let p = plan_of(&[
            (10.0, 30.0, 10.0, 0), // 0
            (10.0, 30.0, 10.0, 1), // 1 over 0
            (10.0, 30.0, 10.0, 1), // 2 joins 1's run: after 0, not after 1
            (10.0, 30.0, 10.0, 0), // 3 over the run of 1 and 2
        ]);
        let preds = predecessors(&p);
        assert_eq!(preds[1], vec![0]);
        assert_eq!(preds[2], vec![0]);
        assert_eq!(preds[3], vec![1, 2]);
    }

    #[test]
    fn drawing_in_any_order_the_predecessors_allow_paints_the_plans_picture() {
        // every order that keeps the predecessors first leaves each pixel the colour the
        // plan's order leaves it: reversing each run of one colour is such an order
        let p = plan_of(&[
            (5.0, 40.0, 10.0, 0),
            (20.0, 60.0, 10.5, 1),
            (30.0, 50.0, 11.0, 1),
            (0.0, 25.0, 10.0, 2),
            (10.0, 20.0, 9.5, 2),
            (15.0, 45.0, 10.0, 0),
        ]);
        let preds = predecessors(&p);
        let (w, h) = (p.meta.canvas.width_px, p.meta.canvas.height_px);
        let footprints: Vec<Footprint> = p
            .strokes
            .iter()
            .map(|s| Footprint::of(&s.points, s.width_px, w, h))
            .collect();
        let paint = |order: &[usize]| painted(&p, &footprints, order);
        let order = [0, 2, 1, 4, 3, 5];
        for (k, &j) in order.iter().enumerate() {
            assert!(preds[j].iter().all(|i| order[..k].contains(i)), "{j}");
        }
        assert_eq!(paint(&order), paint(&[0, 1, 2, 3, 4, 5]));
        // an order that breaks a predecessor paints another picture
        // (5 lies over where 1 covers 0, so swapping those two leaves the picture as it is;
        // 5 over 4 is left on top)
        assert!(preds[5].contains(&4));
        let broken_order = [0, 1, 2, 3, 5, 4];
        assert_ne!(paint(&broken_order), paint(&[0, 1, 2, 3, 4, 5]));
        // the figures of a run: in that order none is out of order; 5 before 4, one is
        let at = |order: &[usize]| {
            let mut t = vec![(0.0, 0.0); order.len()];
            for (k, &j) in order.iter().enumerate() {
                t[j] = (k as f64, k as f64 + 0.5);
            }
            t
        };
        let kept = paint_order(&p, &preds, &at(&order));
        assert!(kept.covered_pairs >= 4, "{kept:?}");
        assert_eq!((kept.out_of_order, kept.pixels_changed), (0, 0.0));
        let broken = paint_order(&p, &preds, &at(&broken_order));
        assert_eq!(broken.out_of_order, 1, "{broken:?}");
        assert!(
            broken.pixels_changed > 0.0 && broken.pixels_changed < 0.5,
            "{broken:?}"
        );
    }
}
