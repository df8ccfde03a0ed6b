//! Every order on the same strokes: the scene planned once per order — strokes
//! are always grown in the layered raster order and planned without refinement (which works
//! in each order's own drawing order), so every variant draws the same strokes
//! (checked: [`same_strokes`]) — each plan evaluated ([`crate::evaluation`]), and the
//! results as a table ([`table`]), a plot of the progress curves with each order's face
//! onset marked ([`curves_plot`]) and a contact sheet of the partial canvases
//! ([`contact_sheet`]).

pub mod contact_sheet;
pub mod curves_plot;
pub mod table;

use crate::error::{CoreError, Result};
use crate::evaluation::face::FaceFrames;
use crate::evaluation::{
    EvalParams, Evaluation, FaceOnset, Snapshot, evaluate_for_faces, evaluate_keeping,
};
use crate::params::{CellOrder, Order};
use crate::plan::{Plan, PlanParams};
use crate::planner::{Painting, plan_scene};
use crate::scene::Scene;

/// One order of the comparison: a drawing order and, for the orders that keep cells, the
/// order inside a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Variant {
    /// Row label: the order's name, `+tour` for the tour inside cells.
    pub label: &'static str,
    pub order: Order,
    pub cell_order: CellOrder,
}

/// The orders compared: the paper's layered order (raster inside cells), the same with the
/// tour, interleaved, and the baselines.
pub const VARIANTS: [Variant; 6] = [
    Variant {
        label: "layered",
        order: Order::Layered,
        cell_order: CellOrder::Raster,
    },
    Variant {
        label: "layered+tour",
        order: Order::Layered,
        cell_order: CellOrder::Tour,
    },
    Variant {
        label: "interleaved",
        order: Order::Interleaved,
        cell_order: CellOrder::Raster,
    },
    Variant {
        label: "random",
        order: Order::Random,
        cell_order: CellOrder::Raster,
    },
    Variant {
        label: "scanline",
        order: Order::Scanline,
        cell_order: CellOrder::Raster,
    },
    Variant {
        label: "coarse-to-fine",
        order: Order::CoarseToFine,
        cell_order: CellOrder::Raster,
    },
];

/// Fractions of the strokes shown on the contact sheet.
pub const SHEET_FRACTIONS: [f64; 4] = [0.1, 0.25, 0.5, 1.0];

/// One variant planned and evaluated.
#[derive(Debug, Clone)]
pub struct Compared {
    pub variant: Variant,
    pub painting: Painting,
    pub evaluation: Evaluation,
    /// The canvases at [`SHEET_FRACTIONS`].
    pub snapshots: Vec<Snapshot>,
}

/// `scene` planned with `base` in `variant`'s order, unrefined so that every variant draws
/// the same strokes.
fn planned(scene: &Scene, base: &PlanParams, variant: Variant) -> Result<Painting> {
    let params = PlanParams {
        order: variant.order,
        cell_order: variant.cell_order,
        refine_passes: 0,
        ..base.clone()
    };
    plan_scene(scene, &params, &mut |_, _, _| {})
}

/// Plans `scene` with `base` in `variant`'s order (see [`planned`]) and evaluates the plan.
pub fn compare_variant(
    scene: &Scene,
    base: &PlanParams,
    variant: Variant,
    eval: &EvalParams,
) -> Result<Compared> {
    let painting = planned(scene, base, variant)?;
    let (evaluation, snapshots) = evaluate_keeping(&painting.plan, scene, eval, &SHEET_FRACTIONS)?;
    Ok(Compared {
        variant,
        painting,
        evaluation,
        snapshots,
    })
}

/// [`compare_variant`] with the face onset measured by `detect` on the variant's
/// [`FaceFrames`] (the detector runs outside ld-core).
pub fn compare_variant_with_faces<E: From<CoreError>>(
    scene: &Scene,
    base: &PlanParams,
    variant: Variant,
    eval: &EvalParams,
    detect: &(dyn Fn(&FaceFrames) -> std::result::Result<FaceOnset, E> + Sync),
) -> std::result::Result<Compared, E> {
    let painting = planned(scene, base, variant)?;
    let (mut evaluation, snapshots, frames) =
        evaluate_for_faces(&painting.plan, scene, eval, &SHEET_FRACTIONS)?;
    evaluation.face = detect(&frames)?;
    Ok(Compared {
        variant,
        painting,
        evaluation,
        snapshots,
    })
}

/// Every variant of [`VARIANTS`], one after the other.
pub fn compare_orders(
    scene: &Scene,
    base: &PlanParams,
    eval: &EvalParams,
) -> Result<Vec<Compared>> {
    VARIANTS
        .iter()
        .map(|&v| compare_variant(scene, base, v, eval))
        .collect()
}

/// A stroke with its order-free identity: everything but its index, its points in a
/// direction of their own (a stroke drawn reversed is the same stroke).
fn fingerprint(s: &crate::plan::Stroke) -> (i32, usize, usize, u32, Vec<(u32, u32)>) {
    let fwd: Vec<(u32, u32)> = s
        .points
        .iter()
        .map(|p| (p[0].to_bits(), p[1].to_bits()))
        .collect();
    let mut rev = fwd.clone();
    rev.reverse();
    (
        s.segment,
        s.frame,
        s.color,
        s.width_px.to_bits(),
        fwd.min(rev),
    )
}

/// Whether every plan draws the same strokes (in any order, any direction).
pub fn same_strokes(plans: &[&Plan]) -> bool {
    let sorted = |p: &Plan| {
        let mut v: Vec<_> = p.strokes.iter().map(fingerprint).collect();
        v.sort();
        v
    };
    let mut it = plans.iter();
    let Some(first) = it.next().map(|p| sorted(p)) else {
        return true;
    };
    it.all(|p| sorted(p) == first)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic;

    #[test]
    fn every_variant_draws_the_same_strokes() {
        let scene = synthetic::scene(80, 64);
        let base = PlanParams {
            n: 300,
            k: Some(4),
            ..PlanParams::default()
        };
        let rows = compare_orders(&scene, &base, &EvalParams::default()).unwrap();
        assert_eq!(rows.len(), VARIANTS.len());
        let plans: Vec<&Plan> = rows.iter().map(|r| &r.painting.plan).collect();
        assert!(same_strokes(&plans));
        // The tour changes the order inside cells (and so the plan), not the strokes.
        assert_ne!(plans[0].strokes, plans[1].strokes);
        let mut fewer = plans[1].clone();
        fewer.strokes.pop();
        assert!(!same_strokes(&[plans[0], &fewer]));
        for r in &rows {
            assert_eq!(
                r.snapshots.iter().map(|s| s.fraction).collect::<Vec<_>>(),
                SHEET_FRACTIONS.to_vec()
            );
        }
    }
}
