//! One pen (the default) is the planner without a pen set, byte for byte: the plan files (MCAP
//! and JSON) and the painting of a few fitted configurations hash to pinned digests.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use ld_core::plan_io::plan_to_mcap_bytes;
use ld_core::{Order, PlanParams, plan_scene, synthetic};

/// FNV-1a, 64 bits: a digest that is the same on every platform and Rust release.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// (plan.mcap, plan.json, painting) digests of one configuration.
fn digests(params: &PlanParams) -> [u64; 3] {
    let scene = synthetic::scene(120, 90);
    let p = plan_scene(&scene, params, &mut |_, _, _| {}).unwrap();
    [
        fnv1a(&plan_to_mcap_bytes(&p.plan, &|i| i as u64).unwrap()),
        fnv1a(&serde_json::to_vec(&p.plan).unwrap()),
        fnv1a(&p.image.data),
    ]
}

fn cases() -> Vec<(&'static str, PlanParams)> {
    let base = PlanParams {
        n: 300,
        k: Some(5),
        seed: 3,
        ..PlanParams::default()
    };
    vec![
        ("fitted default", base.clone()),
        (
            "interleaved, colours grouped",
            PlanParams {
                order: Order::Interleaved,
                group_colors: true,
                ..base.clone()
            },
        ),
        ("free colours", PlanParams { k: None, ..base }),
    ]
}

#[test]
fn one_pen_plans_hash_to_their_pinned_digests() {
    let got: Vec<(&str, [u64; 3])> = cases()
        .iter()
        .map(|(name, params)| (*name, digests(params)))
        .collect();
    let expected: [(&str, [u64; 3]); 3] = GOLDEN;
    assert_eq!(got, expected);
}

const GOLDEN: [(&str, [u64; 3]); 3] = [
    (
        "fitted default",
        [
            14166243175923776964,
            16736737333848798650,
            15314897795062387562,
        ],
    ),
    (
        "interleaved, colours grouped",
        [
            15339568663226541462,
            899987766847990025,
            13872320250698104393,
        ],
    ),
    (
        "free colours",
        [
            14109049156577303356,
            4165188808086237609,
            17576750616996655539,
        ],
    ),
];
