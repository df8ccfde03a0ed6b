//! `ld-cli pens chart` and `ld-cli pens measure` through the real binary, with a fake sidecar
//! (a shell script given as `--python`) standing in for OpenCV: the chart draws the markers'
//! bits the sidecar gives, one SVG layer per pen, a PNG at 10 px per mm; a sidecar that gives
//! broken bits is its fault (exit 3); a pen file too big for the paper is the user's (exit 2);
//! the measured colours go into the pen file written back; a photo the sidecar refuses exits 2
//! with its one line and writes nothing. The real sidecar on synthetic photos is tested in
//! py/tests/test_pens_chart.py.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::sidecar::{fake_interpreter, photo};
use common::{ld_cli, s};

const PENS: &str = r##"
paper = "#f8f4ec"
[[pen]]
name = "red 68/40"
color = "#c0302a"
width_mm = 0.8
kind = "felt tip"
[[pen]]
name = "blue"
color = "#2040a0"
width_mm = 1.5
"##;

/// Marker bits as the fake sidecar prints them: a black border, and inside it marker `id`'s
/// own pattern (cell (1, 1 + id) white).
fn markers_reply(border: bool) -> String {
    let marker = |id: usize| {
        let rows: Vec<String> = (0..6)
            .map(|r| {
                let cells: Vec<&str> = (0..6)
                    .map(|c| {
                        let edge = r == 0 || r == 5 || c == 0 || c == 5;
                        let black = if edge {
                            border
                        } else {
                            !(r == 1 && c == 1 + id)
                        };
                        if black { "1" } else { "0" }
                    })
                    .collect();
                format!("[{}]", cells.join(","))
            })
            .collect();
        format!("{{\"id\": {id}, \"bits\": [{}]}}", rows.join(","))
    };
    let list: Vec<String> = (0..4).map(marker).collect();
    format!(
        "{{\"ok\": true, \"dictionary\": \"DICT_4X4_50\", \"markers\": [{}]}}",
        list.join(",")
    )
}

struct Setup {
    _dir: tempfile::TempDir,
    root: PathBuf,
    pens: String,
}

fn setup() -> Setup {
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path().to_path_buf();
    let pens = root.join("pens.toml");
    std::fs::write(&pens, PENS).unwrap();
    Setup {
        pens: s(&pens).to_string(),
        _dir: dir,
        root,
    }
}

/// A fake interpreter (a shell script given as `--python`) that answers `-m
/// ldcore.perception chart markers` with `markers` and `… chart measure …` with `measure`
/// (shell: may print and exit).
fn sidecar(root: &Path, markers: &str, measure: &str) -> String {
    let script = format!(
        "#!/bin/sh\ncase \"$*\" in\n  *'chart markers'*) echo '{markers}' ;;\n  *'chart measure'*) {measure} ;;\n  *) echo \"unexpected: $*\" >&2; exit 3 ;;\nesac\n"
    );
    s(&fake_interpreter(root, &script)).to_string()
}

impl Setup {
    /// `ld-cli pens chart PENS -o ROOT/chart --python PYTHON EXTRA…`; the output folder.
    fn chart(&self, python: &str, extra: &[&str]) -> (Output, PathBuf) {
        let out = self.root.join("chart");
        let mut args = vec![
            "pens",
            "chart",
            &self.pens,
            "-o",
            s(&out),
            "--python",
            python,
        ];
        args.extend(extra);
        (ld_cli(&args), out)
    }

    /// `ld-cli pens measure PHOTO --pens PENS -o ROOT/measured.toml --python PYTHON
    /// EXTRA…`; the file it writes.
    fn measure(&self, python: &str, extra: &[&str]) -> (Output, PathBuf) {
        let photo = photo(&self.root);
        let out = self.root.join("measured.toml");
        let mut args = vec![
            "pens",
            "measure",
            s(&photo),
            "--pens",
            &self.pens,
            "-o",
            s(&out),
            "--python",
            python,
        ];
        args.extend(extra);
        (ld_cli(&args), out)
    }
}

/// `o` failed with `code` and one line holding each of `says`, and `out` was not written.
fn assert_refused(o: &Output, out: &Path, code: i32, says: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for want in says {
        assert!(err.contains(want), "expected «{want}» in «{err}»");
    }
    assert!(!out.exists(), "{} was written", out.display());
}

fn pixel(png: &image::RgbImage, x_mm: f64, y_mm: f64) -> [u8; 3] {
    png.get_pixel((x_mm * 10.0) as u32, (y_mm * 10.0) as u32).0
}

#[test]
fn the_chart_draws_the_sidecars_markers_and_a_layer_per_pen() {
    let t = setup();
    let python = sidecar(&t.root, &markers_reply(true), "exit 9");
    let (o, out) = t.chart(&python, &["--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["pens"], 2);
    assert_eq!(summary["paper_mm"], serde_json::json!([160.0, 200.0]));
    assert_eq!(summary["markers"]["side_mm"], 24.0);
    let svg = std::fs::read_to_string(out.join("chart.svg")).unwrap();
    assert!(svg.contains("width=\"160mm\" height=\"200mm\" viewBox=\"0 0 160 200\""));
    assert!(svg.contains("inkscape:label=\"2 red 68/40\" stroke=\"#c0302a\" stroke-width=\"0.8\""));
    assert!(svg.contains("inkscape:label=\"3 blue\" stroke=\"#2040a0\" stroke-width=\"1.5\""));
    assert!(svg.contains(">red 68/40</text>") && svg.contains(">paper</text>"));
    let png = image::open(out.join("chart.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1600, 2000), "10 px per mm");
    // The markers: 24 mm squares 6 mm from the corners, 4 mm cells; marker `id` has its
    // cell (row 1, column 1 + id) white, as the sidecar said, and the rest black.
    let corners = [(6.0, 6.0), (130.0, 6.0), (130.0, 170.0), (6.0, 170.0)];
    for (id, (x, y)) in corners.into_iter().enumerate() {
        for r in 0..6 {
            for c in 0..6 {
                let want_white = r == 1 && c == 1 + id;
                let got = pixel(&png, x + 4.0 * c as f64 + 2.0, y + 4.0 * r as f64 + 2.0);
                let want = if want_white {
                    [248, 244, 236]
                } else {
                    [0, 0, 0]
                };
                assert_eq!(got, want, "marker {id} cell ({r}, {c})");
            }
        }
    }
    assert_eq!(
        pixel(&png, 80.0, 3.0),
        [248, 244, 236],
        "the paper's colour"
    );
}

#[test]
fn broken_marker_bits_are_the_sidecars_fault_and_write_nothing() {
    let t = setup();
    let python = sidecar(&t.root, &markers_reply(false), "exit 9");
    let (o, out) = t.chart(&python, &[]);
    assert_refused(&o, &out, 3, &["perception sidecar", "no black border"]);
}

#[test]
fn a_pen_file_too_big_for_the_paper_exits_2_naming_it() {
    let t = setup();
    let python = sidecar(&t.root, &markers_reply(true), "exit 9");
    let (o, out) = t.chart(&python, &["--paper", "40x40mm"]);
    assert_refused(&o, &out, 2, &["2 pens do not fit", "40x40 mm"]);
}

#[test]
fn measured_colours_go_into_the_pen_file_written_back() {
    let t = setup();
    let reply = r#"{"ok": true, "pens": [{"name": "red 68/40", "rgb": [180, 50, 44]}, {"name": "blue", "rgb": [32, 64, 160]}], "paper": [248, 244, 236], "paper_photo": [200, 190, 170], "markers": [0, 1, 2, 3], "reprojection_px": 0.4}"#;
    let python = sidecar(&t.root, "{}", &format!("echo '{reply}'"));
    let (o, out) = t.measure(&python, &["--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# The pens of pens.toml with the colours measured from photo.png"));
    let back = ld_core::pen_file::PenFile::parse(&text, "measured").unwrap();
    assert_eq!(back.pen[0].color, [180, 50, 44]);
    assert_eq!(back.pen[0].kind.as_deref(), Some("felt tip"));
    assert_eq!(back.pen[1].color, [32, 64, 160]);
    assert_eq!(back.pen[1].width_mm, 1.5);
    assert_eq!(back.paper, Some([248, 244, 236]));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["pens"][1]["delta_e00"], 0.0);
    let de = summary["pens"][0]["delta_e00"].as_f64().unwrap();
    assert!(de > 1.0 && de < 10.0, "{summary}");
    assert_eq!(summary["pens"][0]["nominal"], "#c0302a");
    assert_eq!(summary["pens"][0]["measured"], "#b4322c");
}

#[test]
fn a_photo_the_sidecar_refuses_exits_2_with_its_line_and_writes_nothing() {
    let t = setup();
    let python = sidecar(
        &t.root,
        "{}",
        "echo 'ldcore.perception: error: marker 2 (bottom-right) of the chart not found in photo.png (found 3 of 4)' >&2; exit 2",
    );
    let (o, out) = t.measure(&python, &[]);
    let line = "error: marker 2 (bottom-right) of the chart not found in photo.png (found 3 of 4)";
    assert_refused(&o, &out, 2, &[line]);
    assert_eq!(String::from_utf8_lossy(&o.stderr).trim_end(), line);
    // A measurement of other pens than the file's is the sidecar's fault.
    let python = sidecar(
        &t.root,
        "{}",
        r#"echo '{"ok": true, "pens": [{"name": "blue", "rgb": [1, 2, 3]}], "paper": [1, 2, 3]}'"#,
    );
    let (o, out) = t.measure(&python, &[]);
    assert_refused(
        &o,
        &out,
        3,
        &["perception sidecar", "measured 1 of the chart's 2 pens"],
    );
}
