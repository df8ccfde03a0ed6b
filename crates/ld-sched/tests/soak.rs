//! Soak: plans of many kinds — of ld-core's synthetic scenes at several sizes, colour counts,
//! seeds and both groupings, and random strokes crowding the middle line — on the built-in
//! cell with arm margins from 25 to 80 mm and the pens tilted 25° or upright. None is
//! refused: the scheduler falls back to one arm at a time wherever the two block each other,
//! and the verified run keeps the margin — also with the paint order kept, where each arm
//! waits for the strokes it lays its own over. The small version runs with the other tests; the
//! large one (`cargo test --release -p ld-sched --test soak -- --ignored`) takes hundreds of
//! plans, and with `LD_SOAK_PLANS=DIR` every `plan.mcap` under DIR too (real photos' plans).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ld_core::{Plan, PlanParams, Stroke};
use ld_kin::{Cell, Placement};
use ld_sched::{Arms, RunParams};

/// The built-in cell with this arm margin and pen tilt.
fn cell(margin_mm: f64, tilt_deg: f64) -> Placement {
    let mut c = Cell::default();
    c.safety.arm_margin_mm = margin_mm;
    c.pen.tilt_deg = tilt_deg;
    Placement::new(&c).unwrap()
}

/// A plan of ld-core's synthetic scene.
fn synthetic(size_px: usize, n: usize, k: usize, seed: u64, grouped: bool) -> Plan {
    let scene = ld_core::synthetic::scene(size_px, size_px);
    let params = PlanParams {
        n,
        k: Some(k),
        seed,
        group_colors: grouped,
        ..PlanParams::default()
    };
    ld_core::plan_scene(&scene, &params, &mut |_, _, _| {})
        .unwrap()
        .plan
}

/// `n` random short strokes of `colors` colours on the 64 px canvas of `base`, most of them
/// within 12 px (30 mm) of the middle line, where the arms meet.
fn random(base: &Plan, n: usize, colors: usize, seed: u64) -> Plan {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = move || {
        // xorshift64*
        state ^= state >> 12;
        state ^= state << 25;
        state ^= state >> 27;
        (state.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut plan = base.clone();
    let w = plan.meta.canvas.width_px as f64;
    let h = plan.meta.canvas.height_px as f64;
    let palette = plan.meta.palette.clone();
    let colors = colors.min(palette.len()).max(1);
    plan.strokes = (0..n)
        .map(|i| {
            let near = next() < 0.7;
            let x = if near {
                0.5 * w + (next() - 0.5) * 24.0
            } else {
                next() * w
            };
            let y = next() * h;
            let len = 2.0 + 6.0 * next();
            let a = next() * std::f64::consts::TAU;
            let end = [
                (x + len * a.cos()).clamp(0.0, w - 1.0),
                (y + len * a.sin()).clamp(0.0, h - 1.0),
            ];
            let color = (next() * colors as f64) as usize % colors;
            Stroke {
                index: i,
                points: vec![
                    [x.clamp(0.0, w - 1.0) as f32, y as f32],
                    [end[0] as f32, end[1] as f32],
                ],
                width_px: 2.0,
                color,
                rgb: palette[color],
                segment: 1,
                frame: i * 4 / n,
                depth_bin: 0,
            }
        })
        .collect();
    plan.meta.n = n;
    plan
}

/// Every plan on every cell, on all cores: the runs that were refused (none expected) and
/// how many fell back to one arm alone.
fn soak(
    plans: &[(String, Plan)],
    cells: &[(f64, f64)],
    keep_paint_order: bool,
) -> (Vec<String>, usize) {
    let placements: Vec<(f64, f64, Placement)> =
        cells.iter().map(|&(m, t)| (m, t, cell(m, t))).collect();
    let jobs: Vec<(usize, usize)> = (0..plans.len())
        .flat_map(|i| (0..placements.len()).map(move |c| (i, c)))
        .collect();
    let next = Mutex::new(0usize);
    let refused = Mutex::new(Vec::new());
    let fallbacks = Mutex::new(0usize);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let k = {
                        let mut n = next.lock().unwrap();
                        *n += 1;
                        *n - 1
                    };
                    let Some(&(i, c)) = jobs.get(k) else { break };
                    let (name, plan) = &plans[i];
                    let (margin, tilt, p) = &placements[c];
                    let mut params = RunParams::for_placement(p);
                    params.arms = Arms::Both;
                    params.single_arm = false;
                    params.sched.keep_paint_order = keep_paint_order;
                    let what = format!(
                        "{name}, margin {margin} mm, tilt {tilt}°, paint order kept {keep_paint_order}"
                    );
                    match ld_sched::run(plan, p, &params) {
                        Ok(run) => {
                            let s = &run.summary;
                            assert!(
                                s.min_separation.distance_mm >= *margin,
                                "{what}: {:.1} mm",
                                s.min_separation.distance_mm
                            );
                            assert_eq!(s.strokes.left + s.strokes.right, plan.strokes.len());
                            if keep_paint_order {
                                assert_eq!(s.paint_order.out_of_order, 0, "{what}");
                            }
                            if s.one_arm_fallback {
                                *fallbacks.lock().unwrap() += 1;
                            }
                        }
                        Err(e) => refused.lock().unwrap().push(format!("{what}: {e}")),
                    }
                }
            });
        }
    });
    (
        refused.into_inner().unwrap(),
        fallbacks.into_inner().unwrap(),
    )
}

fn report(plans: &[(String, Plan)], cells: &[(f64, f64)], keep_paint_order: bool) {
    let (refused, fallbacks) = soak(plans, cells, keep_paint_order);
    let runs = plans.len() * cells.len();
    eprintln!(
        "soak: {runs} runs ({} plans × {} cells), {} refused, {fallbacks} drawn by one arm alone",
        plans.len(),
        cells.len(),
        refused.len()
    );
    assert!(
        refused.is_empty(),
        "{} refused:\n{}",
        refused.len(),
        refused.join("\n")
    );
}

#[test]
fn no_plan_is_refused_at_any_margin_or_tilt() {
    let base = synthetic(64, 12, 3, 0, false);
    let mut plans = Vec::new();
    for (i, &(size, n, k, grouped)) in [(64, 20, 3, false), (96, 24, 4, true)].iter().enumerate() {
        let name = format!("synthetic {size} px, {n} strokes, k {k}, grouped {grouped}");
        plans.push((name, synthetic(size, n, k, i as u64, grouped)));
    }
    for seed in 0..3 {
        plans.push((format!("random {seed}"), random(&base, 16, 2, seed)));
    }
    report(&plans, &[(25.0, 25.0), (50.0, 0.0), (80.0, 25.0)], false);
    // the arms waiting for the strokes they lay theirs over
    report(&plans, &[(25.0, 25.0), (80.0, 0.0)], true);
}

#[test]
fn a_travel_whose_straight_line_the_joints_cannot_follow_is_planned_another_way() {
    // at this margin one arm's straight pen-up travel to a stroke passes where a wrist joint
    // would turn more than the path allows between samples
    let plan = synthetic(64, 500, 5, 15, true);
    report(
        &[(
            "synthetic 64 px, 500 strokes, k 5, grouped, seed 15".into(),
            plan,
        )],
        &[(80.0, 25.0)],
        false,
    );
}

/// Every `plan.mcap` under `dir`.
fn plans_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut entries: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            plans_under(&p, out);
        } else if p.file_name().is_some_and(|n| n == "plan.mcap") {
            out.push(p);
        }
    }
}

#[test]
#[ignore = "hundreds of plans: run by hand in release"]
fn no_plan_of_hundreds_is_refused_at_any_margin_or_tilt() {
    let base = synthetic(64, 12, 3, 0, false);
    let mut plans = Vec::new();
    for seed in 0..24u64 {
        let size = [64, 96, 128][seed as usize % 3];
        let n = [60, 150, 300, 500][seed as usize % 4];
        let k = 2 + seed as usize % 4;
        let grouped = seed % 2 == 1;
        let name =
            format!("synthetic {size} px, {n} strokes, k {k}, grouped {grouped}, seed {seed}");
        plans.push((name, synthetic(size, n, k, seed, grouped)));
    }
    for seed in 0..36u64 {
        let n = [20, 40, 80][seed as usize % 3];
        plans.push((
            format!("random {seed}"),
            random(&base, n, 2 + seed as usize % 3, seed),
        ));
    }
    if let Some(dir) = std::env::var_os("LD_SOAK_PLANS") {
        let mut files = Vec::new();
        plans_under(Path::new(&dir), &mut files);
        for f in files {
            let plan = ld_core::plan_io::read_plan(&f).unwrap();
            plans.push((f.display().to_string(), plan));
        }
    }
    let cells: Vec<(f64, f64)> = [25.0, 35.0, 50.0, 80.0]
        .iter()
        .flat_map(|&m| [(m, 25.0), (m, 0.0)])
        .collect();
    report(&plans, &cells, false);
    report(&plans, &cells, true);
}
