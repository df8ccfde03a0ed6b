//! `eval_2000`: `evaluation::evaluate` of a 2000-stroke plan on a 512×512 scene (k = 12) —
//! what `ld-cli eval` does after reading the files: one replay with six checkpoints, the
//! progress curves (whole canvas and things), coverage, and the order figures.
//!
//! The scene is synthetic by default; set `LD_BENCH_SCENE=path/to/scene.npz` for a real one.

use criterion::{Criterion, criterion_group, criterion_main};
use ld_core::evaluation::{EvalParams, evaluate};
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

fn eval_2000(c: &mut Criterion) {
    let scene = bench_scene();
    let params = PlanParams {
        n: 2000,
        k: Some(12),
        ..PlanParams::default()
    };
    let plan = match plan_scene(&scene, &params, &mut |_, _, _| {}) {
        Ok(p) => p.plan,
        Err(e) => panic!("{e}"),
    };
    let eval = EvalParams {
        mm_per_px: Some(160.0 / 512.0),
        ..EvalParams::default()
    };
    let mut group = c.benchmark_group("eval");
    group.sample_size(10);
    group.bench_function("eval_2000", |b| {
        b.iter(|| match evaluate(&plan, &scene, &eval) {
            Ok(e) => e,
            Err(e) => panic!("{e}"),
        })
    });
    group.finish();
}

criterion_group!(benches, eval_2000);
criterion_main!(benches);
