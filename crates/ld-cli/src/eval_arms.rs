//! `ld-cli eval RUN/run.mcap`: each arm's order as drawn against its strokes in the plan's
//! order. A run.mcap records which arm drew each stroke (`/run/stroke_arm`, contract 4); for
//! each arm its strokes are evaluated twice, in the order it drew them and in the plan's, and
//! the order figures (silhouette-first, things-first, locality, scan-line share) compared.

use serde_json::{Value, json};

use ld_core::evaluation::{EvalParams, Evaluation, evaluate};
use ld_core::{Plan, Scene};
use ld_kin::Side;

/// The order figures of one evaluation: (name, value).
fn order_figures(e: &Evaluation) -> [(&'static str, Option<f64>); 4] {
    [
        ("silhouette_first", e.silhouette_first.share),
        ("things_first", e.things_first.share),
        ("locality_median_step", Some(e.locality.median_step)),
        ("scan_line_share", e.raster_monotonicity.share),
    ]
}

/// `plan` with only `strokes` (indices into it), in that order, renumbered.
fn sub_plan(plan: &Plan, strokes: &[usize]) -> Plan {
    let strokes: Vec<ld_core::Stroke> = strokes
        .iter()
        .filter_map(|&i| plan.strokes.get(i).cloned())
        .enumerate()
        .map(|(k, mut s)| {
            s.index = k;
            s
        })
        .collect();
    let mut meta = plan.meta.clone();
    meta.n = strokes.len();
    Plan { meta, strokes }
}

/// The change from `planned` to `drawn` in % of `planned` (`None` if either is missing or
/// `planned` is 0).
fn change_pct(planned: Option<f64>, drawn: Option<f64>) -> Option<f64> {
    match (planned, drawn) {
        (Some(p), Some(d)) if p.abs() > 0.0 => Some(100.0 * (d - p) / p),
        _ => None,
    }
}

/// Per arm, the order figures of its strokes as drawn and in the plan's order, and the
/// change in %, if the file whose bytes are `file_bytes` records which arm drew each stroke
/// (`None`: it does not, e.g. a plan.mcap or a JSON plan). `plan` is in the plan's order
/// (stroke `i` has index `i`).
pub fn per_arm_orders(
    file_bytes: &[u8],
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
) -> anyhow::Result<Option<Value>> {
    let Some(arms) = ld_sched::trace::logged_stroke_arms(file_bytes)? else {
        return Ok(None);
    };
    let mut out = json!({});
    for side in Side::BOTH {
        let drawn = &arms[side];
        if drawn.is_empty() {
            continue;
        }
        let mut planned = drawn.clone();
        planned.sort_unstable();
        let e_plan = evaluate(&sub_plan(plan, &planned), scene, params)?;
        let e_drawn = evaluate(&sub_plan(plan, drawn), scene, params)?;
        let (mut p, mut d, mut c) = (json!({}), json!({}), json!({}));
        for ((name, fp), (_, fd)) in order_figures(&e_plan)
            .into_iter()
            .zip(order_figures(&e_drawn))
        {
            p[name] = json!(fp);
            d[name] = json!(fd);
            c[name] = json!(change_pct(fp, fd));
        }
        out[side.name()] = json!({
            "strokes": drawn.len(),
            "plan_order": p,
            "drawn_order": d,
            "change_pct": c,
        });
    }
    Ok(Some(out))
}

/// The per-arm figures in lines (what `eval` prints without `--json`).
pub fn describe_arms(arms: &Value) -> String {
    let mut out = String::from(
        "per arm, drawn vs plan order (change %): silhouette-first | things-first | median step | scan-line share\n",
    );
    for side in Side::BOTH {
        let Some(a) = arms.get(side.name()) else {
            continue;
        };
        let cell = |name: &str| {
            let v = |k: &str| a[k][name].as_f64();
            match (v("drawn_order"), v("change_pct")) {
                (Some(d), Some(c)) => format!("{d:.4} ({c:+.1} %)"),
                (Some(d), None) => format!("{d:.4}"),
                _ => "—".into(),
            }
        };
        out.push_str(&format!(
            "{} arm, {} strokes: {} | {} | {} | {}\n",
            side.name(),
            a["strokes"],
            cell("silhouette_first"),
            cell("things_first"),
            cell("locality_median_step"),
            cell("scan_line_share"),
        ));
    }
    out
}
