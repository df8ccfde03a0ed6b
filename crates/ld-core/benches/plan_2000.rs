//! `plan_2000`: a 512×512 scene, N = 2000, k = 4 — seeds, order, strokes (fitted, with the
//! default refinement), render and snapshots (everything `plan_scene` does; file encoding is
//! not included); `plan_2000/layered-plain` times the paper's plain strokes for comparison.
//!
//! The scene is synthetic by default; set `LD_BENCH_SCENE=path/to/scene.npz` to time a real one
//! (e.g. the demo's `out/demo/scene.npz`).

use criterion::{Criterion, criterion_group, criterion_main};
use ld_core::strokes::StrokeMethod;
use ld_core::{Order, PlanParams, Scene, plan_scene, synthetic};

fn bench_scene() -> Scene {
    match std::env::var_os("LD_BENCH_SCENE") {
        Some(p) => match Scene::read_npz(std::path::Path::new(&p)) {
            Ok(s) => s,
            Err(e) => panic!("LD_BENCH_SCENE: {e}"),
        },
        None => synthetic::scene(512, 512),
    }
}

fn plan_2000(c: &mut Criterion) {
    let scene = bench_scene();
    let mut group = c.benchmark_group("plan");
    group.sample_size(20);
    let cases = [
        (Order::Layered, StrokeMethod::Fitted, ""),
        (Order::Interleaved, StrokeMethod::Fitted, ""),
        (Order::Layered, StrokeMethod::Plain, "-plain"),
    ];
    for (order, stroke_method, suffix) in cases {
        let params = PlanParams {
            n: 2000,
            k: Some(4),
            order,
            stroke_method,
            ..PlanParams::default()
        };
        group.bench_function(format!("plan_2000/{order}{suffix}"), |b| {
            b.iter(|| match plan_scene(&scene, &params, &mut |_, _, _| {}) {
                Ok(p) => p,
                Err(e) => panic!("{e}"),
            })
        });
    }
    group.finish();
}

criterion_group!(benches, plan_2000);
criterion_main!(benches);
