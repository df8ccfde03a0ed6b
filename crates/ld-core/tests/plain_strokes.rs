//! `stroke_method = plain` draws the paper's strokes, byte for byte: the plan files (MCAP and
//! JSON) and the painting of a few configurations hash to pinned digests. The raster
//! configuration is the paper's planner throughout (its plain k-means palette too); the three that draw cells as a tour keep
//! its strokes and change only their order inside a cell (and which are drawn end-to-start).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use ld_core::plan_io::plan_to_mcap_bytes;
use ld_core::strokes::StrokeMethod;
use ld_core::{CellOrder, Order, PaletteWeights, PlanParams, plan_scene, synthetic};

/// FNV-1a, 64 bits: a digest that is the same on every platform and Rust release.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

fn plain(params: PlanParams) -> PlanParams {
    PlanParams {
        stroke_method: StrokeMethod::Plain,
        ..params
    }
}

/// (plan.mcap, plan.json, painting) digests of one configuration.
fn digests(params: PlanParams) -> [u64; 3] {
    let scene = synthetic::scene(120, 90);
    let p = plan_scene(&scene, &plain(params), &mut |_, _, _| {}).unwrap();
    [
        fnv1a(&plan_to_mcap_bytes(&p.plan, &|i| i as u64).unwrap()),
        fnv1a(&serde_json::to_vec(&p.plan).unwrap()),
        fnv1a(&p.image.data),
    ]
}

#[test]
fn plain_strokes_hash_to_their_pinned_digests() {
    let base = PlanParams {
        n: 400,
        k: Some(5),
        seed: 3,
        ..PlanParams::default()
    };
    let cases = [
        ("default (layered, tour)", base.clone()),
        (
            "layered, raster",
            PlanParams {
                cell_order: CellOrder::Raster,
                palette_weights: PaletteWeights::Plain,
                ..base.clone()
            },
        ),
        (
            "interleaved, colours grouped",
            PlanParams {
                order: Order::Interleaved,
                group_colors: true,
                ..base.clone()
            },
        ),
        ("free colours", PlanParams { k: None, ..base }),
    ];
    let got: Vec<(&str, [u64; 3])> = cases
        .into_iter()
        .map(|(name, params)| (name, digests(params)))
        .collect();
    let expected: [(&str, [u64; 3]); 4] = GOLDEN;
    assert_eq!(got, expected);
}

const GOLDEN: [(&str, [u64; 3]); 4] = [
    (
        "default (layered, tour)",
        [
            7789659832952427682,
            4798972558305840990,
            15409061020811812475,
        ],
    ),
    (
        "layered, raster",
        [
            2038244197400680425,
            10933532225417613994,
            13608812348102568824,
        ],
    ),
    (
        "interleaved, colours grouped",
        [
            9172169859198874519,
            12029565072378762845,
            6599344423440048105,
        ],
    ),
    (
        "free colours",
        [
            12364188136424776663,
            4427215386500363560,
            4724160376352222745,
        ],
    ),
];
