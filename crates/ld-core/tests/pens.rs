//! Plans drawn with the user's pens: the pens chosen for the photo, every stroke exactly a
//! chosen pen (its colour and its width at the plan's scale) through fitting, refinement, the
//! overdraw cap, pen sets of several widths and colour grouping; the painting on the paper's
//! colour; the pens listed by name; `-n auto` covering the picture.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use ld_core::coverage::{AUTO_BARE_SHARE, Coverage, plan_scene_auto};
use ld_core::footprint::Footprint;
use ld_core::metrics::mae;
use ld_core::pen_file::PenFile;
use ld_core::plan_io::{plan_from_bytes_within, plan_to_mcap_bytes};
use ld_core::plotter::PaperFit;
use ld_core::render::render_on_paper;
use ld_core::{Limits, Painting, PlanParams, Scene, plan_scene, synthetic};

/// Four pens the synthetic scene has no use for, then four of its own colours (the sky, the
/// grass, the thing and its darker stripes).
const PENS: &str = r##"
paper = "#fbf6ea"
[[pen]]
name = "violet 1"
color = "#6a2c91"
width_mm = 4
[[pen]]
name = "magenta 2"
color = "#d0288c"
width_mm = 4
[[pen]]
name = "lemon 3"
color = "#f4f020"
width_mm = 4
[[pen]]
name = "navy 4"
color = "#101850"
width_mm = 4
[[pen]]
name = "sky 5"
color = "#96bee9"
width_mm = 4
[[pen]]
name = "grass 6"
color = "#3c964a"
width_mm = 4
[[pen]]
name = "orange 7"
color = "#e6783a"
width_mm = 4
[[pen]]
name = "stripe 8"
color = "#dc3c28"
width_mm = 4
"##;

fn pens() -> PenFile {
    PenFile::parse(PENS, "test.toml").unwrap()
}

fn scene() -> Scene {
    // 160 px on a 160 × 200 mm sheet: 1 mm a px, so a 4 mm pen is 4 px wide.
    synthetic::scene(160, 120)
}

fn with_pens(file: PenFile, k: Option<usize>, n: usize) -> PlanParams {
    PlanParams {
        n,
        k,
        seed: 3,
        pens: Some(file),
        ..PlanParams::default()
    }
}

fn plan(scene: &Scene, params: &PlanParams) -> Painting {
    plan_scene(scene, params, &mut |_, _, _| {}).unwrap()
}

#[test]
fn the_pens_the_photo_needs_are_chosen_and_paint_it_better_than_the_first_ones() {
    let scene = scene();
    // Without refinement (which may swap pens for others of the file) the palette is the
    // choice itself.
    for refine_passes in [0, 1] {
        let p = plan(
            &scene,
            &PlanParams {
                refine_passes,
                ..with_pens(pens(), Some(4), 900)
            },
        );
        let names: Vec<String> = p
            .plan
            .meta
            .pens
            .iter()
            .map(|p| p.name.clone().unwrap())
            .collect();
        for name in &names {
            assert!(
                ["sky 5", "grass 6", "orange 7", "stripe 8"].contains(&name.as_str()),
                "{refine_passes} passes: {names:?}"
            );
        }
    }
    let chosen = plan(&scene, &with_pens(pens(), Some(4), 900));
    let mut first = pens();
    first.pen.truncate(4);
    let first = plan(&scene, &with_pens(first, None, 900));
    let (good, bad) = (
        mae(&chosen.image.data, &scene.image),
        mae(&first.image.data, &scene.image),
    );
    assert!(good + 20.0 < bad, "chosen {good} vs first four {bad}");
}

/// The pens of the file at the plan's scale, as (rgb, width_px, name, width_mm).
fn file_at_scale(file: &PenFile, scene: &Scene) -> Vec<([u8; 3], f32, String, f64)> {
    let fit = PaperFit::new(scene.width_px, scene.height_px, Some((160.0, 200.0)), 0.0).unwrap();
    file.pen
        .iter()
        .map(|p| {
            (
                p.color,
                (p.width_mm / fit.mm_per_px) as f32,
                p.name.clone(),
                p.width_mm,
            )
        })
        .collect()
}

#[test]
fn every_stroke_is_one_of_the_chosen_pens_at_its_width_whatever_the_plan_does() {
    let scene = scene();
    // The same pens at a broad width too: a pen set of two widths.
    let mut file = pens();
    let broad: Vec<_> = file
        .pen
        .iter()
        .map(|p| {
            let mut b = p.clone();
            b.name = format!("{} broad", p.name);
            b.width_mm = 10.0;
            b
        })
        .collect();
    file.pen.extend(broad);
    let drawer = file_at_scale(&file, &scene);
    let variants: Vec<(&str, PlanParams)> = vec![
        (
            "refined twice",
            PlanParams {
                refine_passes: 2,
                ..with_pens(file.clone(), Some(6), 700)
            },
        ),
        (
            "grouped, capped",
            PlanParams {
                group_colors: true,
                max_overdraw: Some(3),
                ..with_pens(file.clone(), Some(6), 700)
            },
        ),
        (
            "every pen, plain strokes",
            PlanParams {
                stroke_method: ld_core::strokes::StrokeMethod::Plain,
                ..with_pens(file.clone(), None, 500)
            },
        ),
    ];
    for (what, params) in variants {
        let p = plan(&scene, &params);
        p.plan.check().unwrap();
        let listed = &p.plan.meta.pens;
        assert!(!listed.is_empty(), "{what}");
        for s in &p.plan.strokes {
            assert_eq!(s.rgb, p.plan.meta.palette[s.color], "{what}");
            assert!(
                drawer.iter().any(|d| d.0 == s.rgb && d.1 == s.width_px),
                "{what}: stroke {} is {:?} at {} px, no pen of the file",
                s.index,
                s.rgb,
                s.width_px
            );
            assert!(
                listed
                    .iter()
                    .any(|pen| pen.color == s.color && pen.width_px == s.width_px),
                "{what}: stroke {} uses no listed pen",
                s.index
            );
        }
        // Each listed pen is the file's pen of that colour and width, by name.
        for pen in listed {
            let rgb = p.plan.meta.palette[pen.color];
            let d = drawer
                .iter()
                .find(|d| d.0 == rgb && d.1 == pen.width_px)
                .unwrap();
            assert_eq!(pen.name.as_deref(), Some(d.2.as_str()), "{what}");
            assert_eq!(pen.rgb, Some(rgb), "{what}");
            assert_eq!(pen.width_mm, Some(d.3), "{what}");
        }
        // At most k pens (6), or every pen without k.
        assert!(
            listed.len() <= params.k.unwrap_or(16),
            "{what}: {}",
            listed.len()
        );
    }
}

#[test]
fn the_painting_is_on_the_papers_colour_and_is_what_its_strokes_render_to() {
    let scene = scene();
    let p = plan(&scene, &with_pens(pens(), Some(4), 40));
    let paper = [0xfb, 0xf6, 0xea];
    assert_eq!(p.plan.paper_rgb(), paper);
    let (w, h) = (scene.width_px, scene.height_px);
    let mut touched = vec![false; w * h];
    for s in &p.plan.strokes {
        for &i in &Footprint::of(&s.points, s.width_px, w, h).pixels {
            touched[i as usize] = true;
        }
    }
    let bare: Vec<usize> = (0..w * h).filter(|&i| !touched[i]).collect();
    assert!(bare.len() > 100, "40 strokes leave some paper");
    for &i in &bare {
        assert_eq!(p.image.data[i * 3..i * 3 + 3], paper, "pixel {i}");
    }
    let all: Vec<usize> = (0..p.plan.strokes.len()).collect();
    let (again, _) = render_on_paper(paper, (w, h), &p.plan.strokes, &all, &[]).unwrap();
    assert_eq!(again, p.image);
    let first_shot = &p.snapshots[0].1;
    assert!(
        bare.iter()
            .all(|&i| first_shot.data[i * 3..i * 3 + 3] == paper)
    );
}

#[test]
fn a_plan_drawn_with_pens_keeps_them_through_its_file() {
    let scene = scene();
    let p = plan(&scene, &with_pens(pens(), Some(3), 200));
    let bytes = plan_to_mcap_bytes(&p.plan, &|i| i as u64).unwrap();
    let back =
        plan_from_bytes_within(&bytes, std::path::Path::new("p.mcap"), &Limits::default()).unwrap();
    assert_eq!(back, p.plan);
    assert_eq!(back.meta.parameters.pens, Some(pens()));
    assert_eq!(back.meta.parameters.paper_size_mm(), [160.0, 200.0]);
    assert_eq!(back.paper_rgb(), [0xfb, 0xf6, 0xea]);
    // The recorded parameters plan the same plan again.
    let again = plan(&scene, &back.meta.parameters);
    assert_eq!(again.plan, p.plan);
}

#[test]
fn n_auto_leaves_at_most_five_percent_of_the_picture_bare() {
    let scene = scene();
    let mut file = pens();
    for p in &mut file.pen {
        p.width_mm = 2.0;
    }
    let (painting, coverage, auto) =
        plan_scene_auto(&scene, &with_pens(file, Some(4), 1), &mut |_, _, _| {}).unwrap();
    assert!(auto.met, "{auto:?}");
    assert!(coverage.bare_share <= AUTO_BARE_SHARE, "{coverage:?}");
    assert_eq!(auto.n, painting.plan.meta.n);
    assert_eq!(Coverage::of_painting(&painting, &scene.image), coverage);
    // A count well under the one chosen leaves more bare.
    let fewer = plan(
        &scene,
        &PlanParams {
            n: auto.n / 3,
            ..painting.plan.meta.parameters.clone()
        },
    );
    assert!(Coverage::of_painting(&fewer, &scene.image).bare_share > 2.0 * AUTO_BARE_SHARE);
}
