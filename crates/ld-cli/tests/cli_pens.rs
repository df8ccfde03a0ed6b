//! `--pens` through the real binary: bad pen files exit 2 with one line naming the file, the
//! entry and the key, writing nothing; a plan drawn with pens reports them, its coverage and
//! its drawing time; `-n auto` covers the picture; the exports keep the pens (SVG layers
//! labelled and stroked per pen, G-code prompts naming them).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;

use common::{ld_cli, s, scene_file};

/// Pens for the synthetic scene (sky, grass, the thing's orange and stripes), and two it has
/// no use for; numbers in names, as real pen names have.
const PENS: &str = r##"
paper = "#fbf6ea"
[[pen]]
name = "Pen 68/41 violet"
color = "#6a2c91"
width_mm = 3
[[pen]]
name = "sky 5"
color = "#96bee9"
width_mm = 3
[[pen]]
name = "grass 6"
color = "#3c964a"
width_mm = 3
[[pen]]
name = "orange & red 7"
color = "#e6783a"
width_mm = 3
[[pen]]
name = "stripe 8"
color = "#dc3c28"
width_mm = 3
[[pen]]
name = "navy 9"
color = "#101850"
width_mm = 3
"##;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    s(&p).to_string()
}

fn assert_bad_input(args: &[&str], out: &Path, expect: &[&str]) {
    let o = ld_cli(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: stderr {err}");
    assert_eq!(
        err.trim_end().lines().count(),
        1,
        "{args:?}: not one line: {err}"
    );
    for e in expect {
        assert!(err.contains(e), "{args:?}: expected «{e}» in «{err}»");
    }
    assert!(!out.exists(), "{args:?}: left output behind");
}

#[test]
fn bad_pen_files_exit_2_naming_the_file_the_entry_and_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 60, 40);
    let out = dir.path().join("out");
    let (sc, o) = (s(&scene), s(&out));
    let cases: Vec<(String, Vec<&str>)> = vec![
        (
            PENS.replace(
                "width_mm = 3\n[[pen]]\nname = \"grass 6\"",
                "width_mm = 21\n[[pen]]\nname = \"grass 6\"",
            ),
            vec!["pen[2] \"sky 5\"", "width_mm"],
        ),
        (
            PENS.replace("#3c964a", "#3c964"),
            vec!["pen[3] \"grass 6\"", "color"],
        ),
        (
            PENS.replace("name = \"navy 9\"", "name = \"sky 5\""),
            vec!["pen[6]", "name", "pen[2]"],
        ),
        (
            PENS.replace("name = \"stripe 8\"", "nme = \"stripe 8\""),
            vec!["pen[5]", "unknown key 'nme'"],
        ),
        (
            PENS.replace(
                "width_mm = 3\n[[pen]]\nname = \"orange",
                "[[pen]]\nname = \"orange",
            ),
            vec!["pen[3] \"grass 6\"", "width_mm is missing"],
        ),
        (
            PENS.replace("paper = \"#fbf6ea\"", "paper = \"beige-ish\""),
            vec!["paper", "beige-ish"],
        ),
        ("paper = \"#ffffff\"\n".into(), vec!["no pen"]),
    ];
    for (i, (text, expect)) in cases.into_iter().enumerate() {
        let file = write(dir.path(), &format!("bad{i}.toml"), &text);
        let mut want = vec![file.as_str()];
        want.extend(expect);
        assert_bad_input(
            &["plan", "--scene", sc, "-n", "50", "--pens", &file, "-o", o],
            &out,
            &want,
        );
    }
    let vp = write(
        dir.path(),
        "vpype.toml",
        "[pen_config.mine]\nlayers = [{ layer_id = 1, name = \"black\", color = \"black\" }]\n",
    );
    let spec = format!("{vp}:mine");
    assert_bad_input(
        &["plan", "--scene", sc, "-n", "50", "--pens", &spec, "-o", o],
        &out,
        &[&vp, "layer_id 1", "pen_width is missing"],
    );
    assert_bad_input(
        &[
            "plan",
            "--scene",
            sc,
            "-n",
            "50",
            "--pens",
            &format!("{vp}:theirs"),
            "-o",
            o,
        ],
        &out,
        &["pen_config.theirs", "mine"],
    );
    let good = write(dir.path(), "good.toml", PENS);
    assert_bad_input(
        &[
            "plan",
            "--scene",
            sc,
            "--pens",
            &good,
            "--width-px",
            "3",
            "-o",
            o,
        ],
        &out,
        &["--width-px"],
    );
    assert_bad_input(
        &["plan", "--scene", sc, "--paper", "160x200mm", "-o", o],
        &out,
        &["--pens"],
    );
    assert_bad_input(
        &[
            "plan", "--scene", sc, "--pens", &good, "--paper", "160x", "-o", o,
        ],
        &out,
        &["--paper"],
    );
    assert_bad_input(
        &[
            "plan",
            "--scene",
            sc,
            "--pens",
            s(&dir.path().join("none.toml")),
            "-o",
            o,
        ],
        &out,
        &["none.toml", "no such file"],
    );
}

#[test]
fn a_plan_with_pens_reports_them_and_exports_keep_them() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 160, 120);
    let pens = write(dir.path(), "pens.toml", PENS);
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "--pens",
        &pens,
        "-k",
        "4",
        "-n",
        "800",
        "--paper",
        "16x20cm",
        "-o",
        s(&out),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["paper_mm"], serde_json::json!([160.0, 200.0]));
    let listed = summary["pens"].as_array().unwrap();
    assert!(!listed.is_empty() && listed.len() <= 4, "{listed:?}");
    for p in listed {
        // 160 px on 160 mm: a 3 mm pen is 3 px.
        assert_eq!(p["width_mm"], 3.0);
        assert_eq!(p["width_px"], 3.0);
        assert!(p["name"].is_string());
    }
    let share = summary["coverage"]["bare_share"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&share), "{summary}");
    assert!(summary["estimate"]["seconds"].as_f64().unwrap() > 0.0);
    let plan = ld_core::plan_io::read_plan(&out.join("plan.mcap")).unwrap();
    assert_eq!(plan.meta.pens.len(), listed.len());

    // plan.svg: one layer per pen, its number first and then its name, stroked in its
    // colour at its width in mm, no path with a width of its own.
    let svg = std::fs::read_to_string(out.join("plan.svg")).unwrap();
    assert!(
        svg.contains(r#"width="160mm" height="200mm""#),
        "the plan's paper"
    );
    let layers = svg.matches(r#"inkscape:groupmode="layer""#).count() - 1;
    assert_eq!(layers, plan.meta.pens.len());
    for pen in &plan.meta.pens {
        let name = pen.name.as_deref().unwrap().replace('&', "&amp;");
        let rgb = plan.meta.palette[pen.color];
        let hex = format!("#{:02x}{:02x}{:02x}", rgb[0], rgb[1], rgb[2]);
        let found = (1..=layers).any(|n| {
            svg.contains(&format!(
                r#"inkscape:label="{n} {name}" id="layer{n}" fill="none" stroke="{hex}" stroke-width="3""#
            ))
        });
        assert!(found, "no layer «N {name}» stroked {hex} at 3 mm");
    }
    assert!(
        !svg.contains("<path id=\"s0\" stroke-width"),
        "paths inherit the pen's width"
    );

    // G-code: the pen-change prompts name the pen.
    let gcode = dir.path().join("plan.gcode");
    let o = ld_cli(&[
        "export",
        s(&out.join("plan.mcap")),
        "--gcode",
        s(&gcode),
        "--profile",
        "marlin",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let export: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        export["paper_mm"],
        serde_json::json!([160.0, 200.0]),
        "the plan's paper by default"
    );
    let g = std::fs::read_to_string(&gcode).unwrap();
    let prompts: Vec<&str> = g.lines().filter(|l| l.starts_with("M0 ")).collect();
    assert!(!prompts.is_empty());
    for line in prompts {
        assert!(
            plan.meta
                .pens
                .iter()
                .any(|p| line.ends_with(p.name.as_deref().unwrap())),
            "{line}"
        );
    }
    for (n, pen) in plan.meta.pens.iter().enumerate() {
        let comment = format!("; pen {} {} #", n + 1, pen.name.as_deref().unwrap());
        assert!(g.contains(&comment), "{comment} missing");
    }
}

#[test]
fn n_auto_covers_the_picture_and_a_short_plan_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 120, 90);
    let pens = write(dir.path(), "pens.toml", PENS);
    let out = dir.path().join("auto");
    let o = ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "--pens",
        &pens,
        "-n",
        "auto",
        "--no-gif",
        "-o",
        s(&out),
        "--json",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["auto_n"]["met"], true, "{summary}");
    assert_eq!(summary["auto_n"]["n"], summary["n"]);
    assert!(
        summary["coverage"]["bare_share"].as_f64().unwrap() <= 0.05,
        "{summary}"
    );
    assert!(err.contains("-n auto: "), "{err}");
    assert!(!err.contains("warning"), "{err}");
    let few = dir.path().join("few");
    let o = ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "--pens",
        &pens,
        "-n",
        "20",
        "--no-gif",
        "-o",
        s(&few),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("warning: 20 strokes leave"), "{err}");
}

#[test]
fn the_default_paper_is_the_cells_canvas() {
    let canvas = ld_kin::Cell::default().canvas;
    assert_eq!(
        ld_core::params::DEFAULT_PAPER_MM,
        [canvas.width_mm, canvas.height_mm]
    );
}

#[test]
fn a_run_with_pens_says_which_pen_goes_into_which_slot_of_which_arm() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 160, 120);
    let pens = write(dir.path(), "pens.toml", PENS);
    let out = dir.path().join("run");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "--pens",
        &pens,
        "-k",
        "4",
        "-n",
        "120",
        "--group-colors",
        "-o",
        s(&out),
        "--json",
    ]); // fmt: skip
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pens_used = summary["plan"]["pens"].as_array().unwrap().clone();
    let md = std::fs::read_to_string(out.join("rack.md")).unwrap();
    let svg = std::fs::read_to_string(out.join("rack.svg")).unwrap();
    let mut strokes = 0;
    for side in ["left", "right"] {
        for slot in summary["racks"][side].as_array().unwrap() {
            let i = slot["slot"].as_u64().unwrap() as usize;
            // slot i holds the plan's pen i, by name, in both printed sheets
            let name = slot["name"].as_str().unwrap();
            assert_eq!(pens_used[i]["name"].as_str(), Some(name), "{slot}");
            assert!(md.contains(&format!("| {} | {name} (", i + 1)), "{md}");
            let escaped = name.replace('&', "&amp;");
            assert!(
                svg.contains(&format!("slot {}: {escaped} (", i + 1)),
                "{svg}"
            );
            strokes += slot["strokes"].as_u64().unwrap();
        }
    }
    assert_eq!(strokes, 120, "every stroke in one arm's rack");
    assert!(
        md.contains("## left arm") && md.contains("## right arm"),
        "{md}"
    );
}
