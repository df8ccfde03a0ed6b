//! Runs the real `ld-cli` binary: `eval`, `compare`, `--cell-order`, and folders of inputs
//! (`plan DIR`, `eval DIR`, `compare DIR`); bad input gives exit code 2, one line on stderr,
//! and writes nothing; a folder with a failing input exits 1 and lists it.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::Output;

use common::{ld_cli, s, scene_file};

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}; stderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn bad_input(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(2),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "one line: {err}");
    assert!(o.stdout.is_empty());
}

fn plan(scene: &Path, out: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "plan",
        "--scene",
        s(scene),
        "-n",
        "400",
        "-k",
        "4",
        "--no-gif",
        "-o",
        s(out),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = ld_cli(&args);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn eval_measures_a_plan_against_its_scene() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 96, 80);
    let out = dir.path().join("p");
    let summary = plan(&scene, &out, &[]);
    let plan_file = out.join("plan.mcap");
    let o = ld_cli(&["eval", s(&plan_file), "--scene", s(&scene), "--json"]);
    ok(&o);
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(e["strokes"], 400);
    let fractions: Vec<f64> = e["progress"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["fraction"].as_f64().unwrap())
        .collect();
    assert_eq!(fractions, vec![0.025, 0.05, 0.1, 0.25, 0.5, 1.0]);
    // The final figures are the planner's own.
    assert_eq!(e["final_mae"], summary["mae"]);
    assert_eq!(e["final_ssim"], summary["ssim"]);
    for key in [
        "progress_things",
        "silhouette_first",
        "things_first",
        "locality",
        "raster_monotonicity",
        "robot",
    ] {
        assert!(e[key].is_object(), "{key}");
    }
    // The built-in cell's canvas: 160 × 200 mm, a 96 × 80 px image fitted 160 mm wide.
    let mm = e["robot"]["mm_per_px"].as_f64().unwrap();
    assert!((mm - 160.0 / 96.0).abs() < 1e-12, "{mm}");
    let px = e["robot"]["pen_up_travel_px"].as_f64().unwrap();
    assert!((e["robot"]["pen_up_travel_mm"].as_f64().unwrap() - px * mm).abs() < 1e-6);
    assert!(e["lpips"].is_null() && e["lpips_note"].as_str().unwrap().contains("LPIPS"));
    assert_eq!(e["silhouette_first"]["band_px"], 4.0);

    let o = ld_cli(&[
        "eval",
        s(&out.join("plan.json")),
        "--scene",
        s(&scene),
        "--band-px",
        "8",
    ]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("silhouette-first share") && text.contains("band 8 px"),
        "{text}"
    );
}

#[test]
fn eval_bad_input_exits_2_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 60, 50);
    let out = dir.path().join("p");
    plan(&scene, &out, &[]);
    let plan_file = out.join("plan.mcap");
    // No scene.
    bad_input(&ld_cli(&["eval", s(&plan_file)]));
    // Another scene's size.
    let other_dir = dir.path().join("other");
    std::fs::create_dir(&other_dir).unwrap();
    let other = scene_file(&other_dir, 50, 60);
    let o = ld_cli(&["eval", s(&plan_file), "--scene", s(&other)]);
    bad_input(&o);
    assert!(String::from_utf8_lossy(&o.stderr).contains("60x50"));
    // A missing plan, a bad band.
    bad_input(&ld_cli(&[
        "eval",
        "/nonexistent/plan.mcap",
        "--scene",
        s(&scene),
    ]));
    bad_input(&ld_cli(&[
        "eval",
        s(&plan_file),
        "--scene",
        s(&scene),
        "--band-px",
        "0",
    ]));
}

#[test]
fn cell_order_raster_leaves_the_plan_as_before_and_tour_records_itself() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 96, 80);
    let (raster, tour) = (dir.path().join("raster"), dir.path().join("tour"));
    plan(&scene, &raster, &["--cell-order", "raster"]);
    plan(&scene, &tour, &[]);
    let read = |d: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("plan.json")).unwrap()).unwrap()
    };
    let (r, t) = (read(&raster), read(&tour));
    assert!(r["meta"]["parameters"].get("cell_order").is_none());
    assert_eq!(t["meta"]["parameters"]["cell_order"], "tour");
    assert_ne!(r["strokes"], t["strokes"]);
    let eval = |d: &Path| -> serde_json::Value {
        let o = ld_cli(&[
            "eval",
            s(&d.join("plan.mcap")),
            "--scene",
            s(&scene),
            "--json",
        ]);
        ok(&o);
        serde_json::from_slice(&o.stdout).unwrap()
    };
    let (er, et) = (eval(&raster), eval(&tour));
    let travel = |e: &serde_json::Value| e["robot"]["pen_up_travel_px"].as_f64().unwrap();
    assert!(
        travel(&et) < travel(&er),
        "tour {} vs raster {}",
        travel(&et),
        travel(&er)
    );
    bad_input(&ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "--cell-order",
        "spiral",
        "-o",
        s(&dir.path().join("x")),
    ]));
    assert!(!dir.path().join("x").exists());
}

#[test]
fn compare_writes_tables_plot_and_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 96, 80);
    let out = dir.path().join("cmp");
    let o = ld_cli(&[
        "compare",
        s(&scene),
        "-n",
        "300",
        "-k",
        "4",
        "-o",
        s(&out),
        "--json",
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let orders: Vec<&str> = v["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["order"].as_str().unwrap())
        .collect();
    assert_eq!(
        orders,
        vec![
            "layered",
            "layered+tour",
            "interleaved",
            "random",
            "scanline",
            "coarse-to-fine"
        ]
    );
    let full: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(full["same_strokes"], true);
    assert!(full["evaluations"]["random"]["progress"].is_object());
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| ")).count(),
        7,
        "{md}"
    );
    let plot = image::open(out.join("progress.png")).unwrap();
    assert!(plot.width() > 500);
    let sheet = image::open(out.join("contact.png")).unwrap();
    // Six rows of 200 px canvases, four columns.
    assert!(sheet.height() > 6 * 200 && sheet.width() > 4 * 200);
    assert!(!std::fs::read_dir(&out).unwrap().any(|e| {
        e.unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with(".ld-staging")
    }));

    let bad = dir.path().join("bad");
    bad_input(&ld_cli(&["compare", s(&scene), "-n", "0", "-o", s(&bad)]));
    assert!(!bad.exists(), "nothing written");
    bad_input(&ld_cli(&["compare", "/nonexistent.npz", "-o", s(&bad)]));
    assert!(!bad.exists(), "nothing written");
}

#[test]
fn a_folder_is_planned_evaluated_and_compared_failures_listed() {
    let dir = tempfile::tempdir().unwrap();
    let scenes = dir.path().join("scenes");
    for (name, w, h) in [("a", 64, 48), ("b", 48, 64)] {
        let sub = dir.path().join(name);
        std::fs::create_dir_all(&sub).unwrap();
        let f = scene_file(&sub, w, h);
        std::fs::create_dir_all(&scenes).unwrap();
        std::fs::rename(f, scenes.join(format!("{name}.npz"))).unwrap();
    }
    std::fs::write(scenes.join("broken.npz"), b"not a zip").unwrap();
    std::fs::write(scenes.join("notes.txt"), b"ignored").unwrap();
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "plan",
        s(&scenes),
        "-n",
        "200",
        "-k",
        "3",
        "--no-gif",
        "-o",
        s(&out),
        "--jobs",
        "2",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["inputs"], 3);
    assert_eq!(v["succeeded"], 2);
    assert_eq!(v["failed"][0]["name"], "broken");
    assert!(out.join("a/plan.mcap").is_file() && out.join("b/plan.mcap").is_file());
    assert!(
        !out.join("broken").exists(),
        "a failed input leaves nothing"
    );
    let md = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        md.contains("| a | scene | 200 |") && md.contains("broken"),
        "{md}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("1 of 3 inputs failed"));

    // Every plan of the folder against its scene, by name.
    let o = ld_cli(&["eval", s(&out), "--scene", s(&scenes), "--json"]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["succeeded"], 2);
    assert_eq!(v["rows"][0]["name"], "a");
    assert!(v["rows"][1]["silhouette_first"]["share"].is_number());

    std::fs::remove_file(scenes.join("broken.npz")).unwrap();
    let cmp = dir.path().join("cmp");
    let o = ld_cli(&["compare", s(&scenes), "-n", "150", "-o", s(&cmp)]);
    ok(&o);
    let md = std::fs::read_to_string(cmp.join("summary.md")).unwrap();
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| a |")).count(),
        6,
        "{md}"
    );
    assert!(cmp.join("b/contact.png").is_file());

    // A folder with nothing to do is bad input.
    let empty = dir.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    bad_input(&ld_cli(&[
        "plan",
        s(&empty),
        "-o",
        s(&dir.path().join("o2")),
    ]));
    assert!(!dir.path().join("o2").exists());
}
