//! How the pens are chosen, measured: a scene planned with k of a pen file's pens picked four
//! ways, at the same N, paper and width, and each painting's MAE / SSIM against the photo.
//!
//! - `chosen`: the planner's choice ([`ld_core::pen_choice`]: k-medoids over the pens).
//! - `first-k`: the file's first k pens.
//! - `nearest-to-k-means`: the pen nearest (in the plan's colour space) to each centre of the
//!   photo's k-means palette (fewer than k pens when two centres share a pen).
//! - `k-means`: no pens at all, the unconstrained k-means palette, strokes at the finest pen's
//!   width in px.
//!
//! Besides each painting's figures, `quantised` is the MAE of the photo with every pixel
//! snapped to the nearest colour of the palette or the paper (in RGB): the error the choice
//! itself minimises.
//!
//! ```text
//! cargo run --release -p ld-core --example pen_choice -- SCENE.npz PENS.toml K [N] [WxH_MM]
//! ```
//!
//! Without N, the count `-n auto` chooses for the `chosen` pens is used for all four; the paper
//! is 160 × 200 mm unless given (e.g. `210x297`).

#![allow(clippy::print_stdout)]

use std::process::ExitCode;

use ld_core::color::rgb_to_lab;
use ld_core::coverage::{Coverage, plan_scene_auto};
use ld_core::metrics::{mae, ssim};
use ld_core::palette::Palette;
use ld_core::pen_choice::drawer_at_scale;
use ld_core::pen_file::PenFile;
use ld_core::plotter::parse_size;
use ld_core::{ColorSpace, Painting, PlanParams, Scene, plan_scene};

fn nearest_pens_to_kmeans(
    scene: &Scene,
    file: &PenFile,
    k: usize,
    space: ColorSpace,
) -> ld_core::Result<PenFile> {
    let centres = Palette::kmeans(&scene.image, None, k, space, 0)?.with_exactly(k, &scene.image);
    let at = |c: [u8; 3]| match space {
        ColorSpace::Rgb => c.map(f32::from),
        ColorSpace::Lab => rgb_to_lab(c),
    };
    let d2 = |a: [f32; 3], b: [f32; 3]| (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f32>();
    let mut picked: Vec<usize> = Vec::new();
    for c in centres.colors {
        let best = (0..file.pen.len())
            .min_by(|&a, &b| {
                d2(at(file.pen[a].color), at(c)).total_cmp(&d2(at(file.pen[b].color), at(c)))
            })
            .unwrap_or(0);
        if !picked.contains(&best) {
            picked.push(best);
        }
    }
    picked.sort_unstable();
    Ok(PenFile {
        paper: file.paper,
        pen: picked.into_iter().map(|i| file.pen[i].clone()).collect(),
    })
}

/// MAE of `photo` with each pixel snapped to the nearest of `colors` and `paper` (RGB).
fn quantised_mae(photo: &[u8], colors: &[[u8; 3]], paper: [u8; 3]) -> f64 {
    let all: Vec<[u8; 3]> = colors.iter().copied().chain([paper]).collect();
    let total: u64 = photo
        .chunks_exact(3)
        .map(|p| {
            let d2 = |c: &[u8; 3]| {
                (0..3)
                    .map(|i| (i32::from(p[i]) - i32::from(c[i])).pow(2))
                    .sum::<i32>()
            };
            let c = all.iter().min_by_key(|c| d2(c)).copied().unwrap_or(paper);
            (0..3).map(|i| u64::from(p[i].abs_diff(c[i]))).sum::<u64>()
        })
        .sum();
    total as f64 / photo.len().max(1) as f64
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [scene, pens, k, rest @ ..] = &args[..] else {
        return Err("usage: pen_choice SCENE.npz PENS.toml K [N] [WxH_MM]".into());
    };
    let scene = Scene::read_npz(std::path::Path::new(scene)).map_err(|e| e.to_string())?;
    let file = PenFile::load(pens).map_err(|e| e.to_string())?;
    let k: usize = k.parse().map_err(|_| format!("K: '{k}' is not a number"))?;
    let paper_mm = match rest.get(1) {
        Some(s) => {
            let (w, h) = parse_size(s).map_err(|e| e.to_string())?;
            [w, h]
        }
        None => ld_core::params::DEFAULT_PAPER_MM,
    };
    let with = |pens: PenFile, k: Option<usize>, n: usize| PlanParams {
        n,
        k,
        pens: Some(pens),
        paper_mm: Some(paper_mm),
        ..PlanParams::default()
    };
    let quiet = &mut |_, _, _| {};
    let n = match rest.first() {
        Some(n) => n.parse().map_err(|_| format!("N: '{n}' is not a number"))?,
        None => {
            let (_, _, auto) = plan_scene_auto(&scene, &with(file.clone(), Some(k), 0), quiet)
                .map_err(|e| e.to_string())?;
            auto.n
        }
    };
    let space = PlanParams::default().color_space;
    let first = PenFile {
        paper: file.paper,
        pen: file.pen.iter().take(k).cloned().collect(),
    };
    let nearest = nearest_pens_to_kmeans(&scene, &file, k, space).map_err(|e| e.to_string())?;
    let canvas = (scene.width_px, scene.height_px);
    let finest = drawer_at_scale(&file, canvas, paper_mm)
        .map_err(|e| e.to_string())?
        .iter()
        .map(|d| d.width_px)
        .fold(f32::INFINITY, f32::min);
    let kmeans = PlanParams {
        n,
        k: Some(k),
        width_px: finest,
        ..PlanParams::default()
    };
    let cases = [
        ("chosen", with(file.clone(), Some(k), n)),
        ("first-k", with(first, None, n)),
        ("nearest-to-k-means", with(nearest, None, n)),
        ("k-means", kmeans),
    ];
    println!(
        "scene {}x{} px, paper {}x{} mm, k = {k}, N = {n}, width {finest:.3} px",
        scene.width_px, scene.height_px, paper_mm[0], paper_mm[1]
    );
    println!("| palette | pens | quantised | MAE | SSIM | bare |\n|---|---|---|---|---|---|");
    for (name, params) in cases {
        let p: Painting = plan_scene(&scene, &params, quiet).map_err(|e| e.to_string())?;
        let (w, h) = canvas;
        let coverage = Coverage::of_painting(&p, &scene.image);
        let names: Vec<String> = p
            .plan
            .meta
            .pens
            .iter()
            .filter_map(|pen| pen.name.clone())
            .collect();
        println!(
            "| {name} | {} | {:.2} | {:.2} | {:.4} | {:.1} % |",
            if names.is_empty() {
                format!("{} colours", p.plan.meta.palette.len())
            } else {
                names.join(", ")
            },
            quantised_mae(&scene.image, &p.plan.meta.palette, p.plan.paper_rgb()),
            mae(&p.image.data, &scene.image),
            ssim(&p.image.data, &scene.image, w, h),
            100.0 * coverage.bare_share
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("pen_choice: {e}");
            ExitCode::from(2)
        }
    }
}
