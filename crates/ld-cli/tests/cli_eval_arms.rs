//! Runs the real `ld-cli` binary: `eval RUN/run.mcap` evaluates each arm's strokes in the
//! order it drew them against the plan's order; a plan.mcap has no per-arm figures.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{ld_cli, s, scene_file};

#[test]
fn eval_of_a_run_gives_each_arms_order_figures_against_the_plans() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 64, 64);
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-n",
        "60",
        "-k",
        "3",
        "-o",
        s(&out),
        "--no-gif",
        "--no-single-arm",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let run_mcap = out.join("run.mcap");
    let eval = |path: &std::path::Path, json: bool| {
        let mut args = vec!["eval", s(path), "--scene", s(&scene), "--no-face"];
        if json {
            args.push("--json");
        }
        let o = ld_cli(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let v: serde_json::Value = serde_json::from_str(&eval(&run_mcap, true)).unwrap();
    let arms = &v["arms"];
    for side in ["left", "right"] {
        let a = &arms[side];
        // the arm's strokes as the run drew them
        assert_eq!(a["strokes"], run["strokes"][side], "{side}: {a}");
        for name in [
            "silhouette_first",
            "things_first",
            "locality_median_step",
            "scan_line_share",
        ] {
            let (p, d) = (&a["plan_order"][name], &a["drawn_order"][name]);
            if let (Some(p), Some(d), Some(c)) =
                (p.as_f64(), d.as_f64(), a["change_pct"][name].as_f64())
            {
                assert!((c - 100.0 * (d - p) / p).abs() < 1e-9, "{side} {name}: {a}");
            } else {
                assert!(a["change_pct"][name].is_null(), "{side} {name}: {a}");
            }
        }
    }
    let text = eval(&run_mcap, false);
    assert!(
        text.contains(&format!("left arm, {} strokes", run["strokes"]["left"])),
        "{text}"
    );
    // the plan's own file records no arms
    let v: serde_json::Value = serde_json::from_str(&eval(&out.join("plan.mcap"), true)).unwrap();
    assert!(v.get("arms").is_none(), "{v}");
}
