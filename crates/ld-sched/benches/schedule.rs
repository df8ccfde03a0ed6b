//! Scheduling benchmark: a 2000-stroke plan (the synthetic 512 × 512 scene, k = 4, 700-odd
//! pen changes) on both arms — schedule + verification at the cell's 10 ms + run.mcap
//! (target ≤ 3 s) — on the wide cell (`cells/wide.toml`) and on the small built-in cell, the
//! demo's. The
//! single-arm comparison is left out (it is a second planning of every stroke).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use ld_core::PlanParams;
use ld_kin::{Cell, Placement};
use ld_sched::trace::{TraceParams, run_mcap_bytes};
use ld_sched::{Arms, RunParams};

fn bench(c: &mut Criterion) {
    let scene = ld_core::synthetic::scene(512, 512);
    let params = PlanParams {
        n: 2000,
        k: Some(4),
        ..PlanParams::default()
    };
    let plan = ld_core::plan_scene(&scene, &params, &mut |_, _, _| {})
        .unwrap()
        .plan;
    let wide = Cell::from_toml_str(include_str!("../cells/wide.toml")).unwrap();
    let cells = [
        ("wide cell", Placement::new(&wide).unwrap()),
        ("built-in cell", Placement::default_cell().unwrap()),
    ];
    let mut g = c.benchmark_group("schedule_2000");
    g.sample_size(10).measurement_time(Duration::from_secs(30));
    for (name, placement) in &cells {
        let mut rp = RunParams::for_placement(placement);
        rp.single_arm = false;
        rp.arms = Arms::Both;
        g.bench_function(format!("schedule+verify+mcap, {name}"), |b| {
            b.iter(|| {
                let run = ld_sched::run(&plan, placement, &rp).unwrap();
                let bytes =
                    run_mcap_bytes(&plan, placement, &run, &TraceParams::default()).unwrap();
                black_box(bytes.len())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
