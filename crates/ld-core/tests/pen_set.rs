//! A pen set (`widths_px`): each prediction's first strokes take the broad pens and its last
//! ones the fine pens, refinement keeps every stroke's width, the plan lists its pens, and
//! the plotter exports get one layer per pen.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use ld_core::gcode::{Profile, plan_to_gcode};
use ld_core::pens::{Pen, set_pen_widths};
use ld_core::plan_io::{plan_from_bytes_within, plan_to_mcap_bytes};
use ld_core::plotter::PaperFit;
use ld_core::svg::{SvgLayers, plan_to_svg};
use ld_core::{Limits, Order, Painting, PlanParams, plan_scene, synthetic};

fn two_pens(refine_passes: usize) -> PlanParams {
    let mut p = PlanParams {
        n: 400,
        k: Some(5),
        seed: 4,
        refine_passes,
        ..PlanParams::default()
    };
    set_pen_widths(&mut p, &[6.0, 16.0]).unwrap();
    p
}

fn plan(params: &PlanParams) -> Painting {
    let scene = synthetic::scene(160, 120);
    plan_scene(&scene, params, &mut |_, _, _| {}).unwrap()
}

#[test]
fn broad_pens_block_in_each_prediction_and_fine_ones_finish_it() {
    let p = plan(&two_pens(1));
    let strokes = &p.plan.strokes;
    assert_eq!(strokes.len(), 400);
    assert_eq!(p.plan.meta.palette.len(), 5);
    for pred in &p.plan.meta.predictions {
        let widths: Vec<f32> = strokes
            .iter()
            .filter(|s| s.segment == pred.segment)
            .map(|s| s.width_px)
            .collect();
        let broad = widths.iter().filter(|&&w| w == 16.0).count();
        let fine = widths.iter().filter(|&&w| w == 6.0).count();
        assert_eq!(broad + fine, widths.len(), "only the two pens");
        // Half of each prediction's strokes (rounded up) take the broad pen.
        assert_eq!(broad, widths.len().div_ceil(2), "segment {}", pred.segment);
        // Frames run far to near: no fine stroke comes in a frame before a broad one.
        let frame_of = |w: f32| {
            strokes
                .iter()
                .filter(move |s| s.segment == pred.segment && s.width_px == w)
                .map(|s| s.frame)
        };
        if let (Some(last_broad), Some(first_fine)) = (frame_of(16.0).max(), frame_of(6.0).min()) {
            assert!(last_broad <= first_fine, "segment {}", pred.segment);
        }
    }
    // The plan lists exactly the pens its strokes use, broad ones first.
    let mut used: Vec<Pen> = Vec::new();
    for s in strokes {
        let pen = Pen {
            color: s.color,
            width_px: s.width_px,
            ..Pen::default()
        };
        if !used.contains(&pen) {
            used.push(pen);
        }
    }
    let pens = &p.plan.meta.pens;
    assert_eq!(pens.len(), used.len());
    assert!(used.iter().all(|u| pens.contains(u)));
    assert!(pens.windows(2).all(|w| w[0].width_px >= w[1].width_px));
    p.plan.check().unwrap();
}

#[test]
fn refinement_keeps_each_strokes_pen_width_and_never_raises_the_error() {
    let (before, after) = (plan(&two_pens(0)), plan(&two_pens(2)));
    let widths = |p: &Painting| {
        p.plan
            .strokes
            .iter()
            .map(|s| s.width_px)
            .collect::<Vec<_>>()
    };
    assert_eq!(widths(&after), widths(&before));
    let r = after
        .plan
        .meta
        .fit
        .as_ref()
        .unwrap()
        .refine
        .as_ref()
        .unwrap();
    assert!(r.error_after <= r.error_before);
    assert!(
        r.reshaped + r.replaced > 0,
        "refinement changed strokes: {r:?}"
    );
    // Every broad stroke's shape was judged at its own width: the painting is its strokes.
    let all: Vec<usize> = (0..after.plan.strokes.len()).collect();
    let (w, h) = (after.image.width_px, after.image.height_px);
    let (rendered, _) =
        ld_core::render::render_in_order(w, h, &after.plan.strokes, &all, &[]).unwrap();
    assert_eq!(rendered, after.image);
}

#[test]
fn a_pen_set_plan_reads_back_and_exports_one_layer_per_pen() {
    let p = plan(&PlanParams {
        order: Order::Interleaved,
        ..two_pens(1)
    });
    let json = serde_json::to_vec(&p.plan).unwrap();
    let back = plan_from_bytes_within(&json, Path::new("plan.json"), &Limits::default()).unwrap();
    assert_eq!(back, p.plan);
    let mcap = plan_to_mcap_bytes(&p.plan, &|i| i as u64).unwrap();
    let back = plan_from_bytes_within(&mcap, Path::new("plan.mcap"), &Limits::default()).unwrap();
    assert_eq!(back, p.plan);

    let pens = p.plan.pen_indices();
    let fit = PaperFit::new(160, 120, None, 0.0).unwrap();
    let (svg, sum) = plan_to_svg(&p.plan, &fit, SvgLayers::ByColor);
    assert_eq!(sum.layers, p.plan.meta.pens.len(), "one layer per pen");
    for pen in &p.plan.meta.pens {
        let width_mm = f64::from(pen.width_px) * fit.mm_per_px;
        let label = format!(
            "{} {}mm\"",
            ld_core::plotter::hex(p.plan.meta.palette[pen.color]),
            (width_mm * 1000.0).round() / 1000.0
        );
        assert!(svg.contains(&label), "{label}");
    }
    let changes = pens.windows(2).filter(|w| w[0] != w[1]).count();
    let (_, exact) = plan_to_svg(&p.plan, &fit, SvgLayers::Exact);
    assert_eq!(exact.pen_changes, changes);
    let order: Vec<usize> = (0..p.plan.strokes.len()).collect();
    let profile = Profile::load("grbl-z").unwrap();
    let (_, g) = plan_to_gcode(&p.plan, &fit, &profile, &order);
    assert_eq!(g.pen_changes, changes);
    // A broad and a fine stroke of one colour are different pens.
    let colours_only = {
        let s = &p.plan.strokes;
        (1..s.len())
            .filter(|&i| s[i].color != s[i - 1].color)
            .count()
    };
    assert!(changes > colours_only, "{changes} vs {colours_only}");
}

#[test]
fn a_stroke_outside_the_listed_pens_is_refused_and_old_plans_have_a_pen_per_colour() {
    let p = plan(&two_pens(0));
    let mut bad = p.plan.clone();
    bad.strokes[0].width_px = 9.0;
    let err = bad.check().unwrap_err();
    assert!(err.contains("uses no pen of meta.pens"), "{err}");
    let one = plan(&PlanParams {
        widths_px: None,
        ..two_pens(0)
    });
    assert!(one.plan.meta.pens.is_empty());
    assert_eq!(one.plan.pens().len(), one.plan.meta.palette.len());
    let colours: Vec<usize> = one.plan.strokes.iter().map(|s| s.color).collect();
    assert_eq!(one.plan.pen_indices(), colours);
}
