//! Fixtures shared by the unit tests: small synthetic plans and the built-in cell, each made
//! once per test binary.

use std::sync::OnceLock;

use ld_core::{Plan, PlanParams, Stroke};
use ld_kin::Placement;

/// A 16-stroke, 3-colour plan of ld-core's synthetic 64 × 64 scene.
pub(crate) fn plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let scene = ld_core::synthetic::scene(64, 64);
        let params = PlanParams {
            n: 16,
            k: Some(3),
            ..PlanParams::default()
        };
        match ld_core::plan_scene(&scene, &params, &mut |_, _, _| {}) {
            Ok(out) => out.plan,
            Err(e) => panic!("synthetic plan: {e}"),
        }
    })
}

/// A 160-stroke, 4-colour plan of the synthetic 128 × 128 scene with `group_colors`: long
/// colour runs, both arms near the middle line at once (the look-ahead has work to do).
pub(crate) fn grouped_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let scene = ld_core::synthetic::scene(128, 128);
        let params = PlanParams {
            n: 160,
            k: Some(4),
            group_colors: true,
            ..PlanParams::default()
        };
        match ld_core::plan_scene(&scene, &params, &mut |_, _, _| {}) {
            Ok(out) => out.plan,
            Err(e) => panic!("synthetic plan: {e}"),
        }
    })
}

/// The fixture plan's canvas (64 px: the built-in cell's 160 mm square, 2.5 mm per px) and
/// palette with these straight strokes 2 px wide instead: (from, to, colour) in px.
pub(crate) fn lines_plan(lines: &[([f32; 2], [f32; 2], usize)]) -> Plan {
    let mut plan = plan().clone();
    let palette = plan.meta.palette.clone();
    plan.strokes = lines
        .iter()
        .enumerate()
        .map(|(i, &(from, to, color))| Stroke {
            index: i,
            points: vec![from, to],
            width_px: 2.0,
            color,
            rgb: palette[color],
            segment: 1,
            frame: 0,
            depth_bin: 0,
        })
        .collect();
    plan.meta.n = plan.strokes.len();
    plan
}

/// The built-in cell.
pub(crate) fn placement() -> &'static Placement {
    static P: OnceLock<Placement> = OnceLock::new();
    P.get_or_init(|| match Placement::default_cell() {
        Ok(p) => p,
        Err(e) => panic!("built-in cell: {e}"),
    })
}

/// The fixture plan scheduled on the built-in cell with the default run parameters.
pub(crate) fn scheduled() -> &'static crate::run::Run {
    static RUN: OnceLock<crate::run::Run> = OnceLock::new();
    RUN.get_or_init(|| {
        let p = placement();
        match crate::run::run(plan(), p, &crate::run::RunParams::for_placement(p)) {
            Ok(r) => r,
            Err(e) => panic!("schedule: {e}"),
        }
    })
}
