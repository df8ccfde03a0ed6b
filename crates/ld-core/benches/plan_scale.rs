//! `plan_scale`: how planning grows with N — a 512×512 scene planned with the default
//! parameters (fitted strokes, refinement, the cell tour, free colours) at N = 2,000 and
//! N = 20,000. Planning is linear in N when the second takes about ten times the first.
//!
//! The scene is synthetic by default; set `LD_BENCH_SCENE=path/to/scene.npz` to time a real one
//! (e.g. the demo's `out/demo/scene.npz`).

use criterion::{Criterion, criterion_group, criterion_main};
use ld_core::{PlanParams, Scene, plan_scene, synthetic};

fn bench_scene() -> Scene {
    match std::env::var_os("LD_BENCH_SCENE") {
        Some(p) => match Scene::read_npz(std::path::Path::new(&p)) {
            Ok(s) => s,
            Err(e) => panic!("LD_BENCH_SCENE: {e}"),
        },
        None => synthetic::scene(512, 512),
    }
}

fn plan_scale(c: &mut Criterion) {
    let scene = bench_scene();
    let mut group = c.benchmark_group("plan_scale");
    group.sample_size(10);
    for n in [2_000, 20_000] {
        let params = PlanParams {
            n,
            ..PlanParams::default()
        };
        group.bench_function(format!("n_{n}"), |b| {
            b.iter(|| match plan_scene(&scene, &params, &mut |_, _, _| {}) {
                Ok(p) => p,
                Err(e) => panic!("{e}"),
            })
        });
    }
    group.finish();
}

criterion_group!(benches, plan_scale);
criterion_main!(benches);
