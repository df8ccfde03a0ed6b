//! IK and planning benchmarks: all IK solutions of one pose (target ≤ 2 µs) and a synthetic
//! 2000-stroke plan → joint paths (target ≤ 200 ms).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ld_kin::synthetic::{self, CANVAS_PX};
use ld_kin::{Branch, IkTolerance, Placement, RobotModel, Side};

const CANVAS: [f64; 2] = [CANVAS_PX, CANVAS_PX];

fn plan_all(placement: &Placement, strokes: &[Vec<[f64; 2]>]) -> usize {
    let mut samples = 0;
    for side in Side::BOTH {
        let home = placement.arm(side).home;
        let refs = synthetic::on_side(placement, strokes, side);
        let paths = placement.plan_strokes(side, &refs, CANVAS, &home).unwrap();
        samples += paths.iter().map(|p| p.samples.len()).sum::<usize>();
    }
    samples
}

fn bench(c: &mut Criterion) {
    let model = RobotModel::ur5e("").unwrap();
    let q = [0.4, -1.2, 1.5, -0.9, 1.1, 0.3];
    let pose = model.tool0_pose(&q);
    c.bench_function("ik/all_branches_one_pose", |b| {
        b.iter(|| black_box(model.ik(black_box(&pose)).unwrap().len()))
    });
    c.bench_function("ik/all_solutions_expanded_one_pose", |b| {
        b.iter(|| black_box(model.ik_all(black_box(&pose)).unwrap().len()))
    });
    let tol = IkTolerance::default();
    let branch = Branch::new(false, false, false);
    c.bench_function("ik/one_branch_one_pose", |b| {
        b.iter(|| black_box(model.ik_branch(black_box(&pose), branch, &tol).unwrap()))
    });

    let placement = Placement::default_cell().unwrap();
    let strokes = synthetic::strokes(2000, 7);
    let n = plan_all(&placement, &strokes);
    eprintln!("2000-stroke plan: {n} joint samples");
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.bench_function("2000_strokes_to_joint_paths", |b| {
        b.iter(|| black_box(plan_all(&placement, black_box(&strokes))))
    });
    g.bench_function("2000_strokes_to_timed_joint_paths", |b| {
        b.iter(|| {
            let mut total = 0.0;
            for side in Side::BOTH {
                let refs = synthetic::on_side(&placement, &strokes, side);
                let home = placement.arm(side).home;
                for p in placement.plan_strokes(side, &refs, CANVAS, &home).unwrap() {
                    total += placement.time_path(&p).unwrap().duration_s();
                }
            }
            black_box(total)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
