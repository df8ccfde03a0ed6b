//! The calibration chart of a pen file: where each pen's patch, the paper patches and the four
//! ArUco markers lie on the sheet ([`ChartLayout`], the one place the chart's geometry is
//! decided), the chart as a plottable SVG and as a PNG of how it should look, and the pen file
//! written back with the colours measured from a photo of it.
//!
//! The sheet (`paper_mm`, y down) carries four markers of OpenCV's `DICT_4X4_50`, ids 0–3 at
//! the top-left, top-right, bottom-right and bottom-left corners, each [`MARKER_CELLS`] cells
//! wide (4 × 4 bits and a black border) with at least one cell of paper around it. Between
//! the top and the bottom markers lies a grid of square patches, one per pen in file order,
//! each with its name beside it (to the right); every row holds one paper patch (a square
//! left bare, at the row's first or last place in turn), and the strips between the markers
//! hold more. The bits of the markers are not made here: the caller passes them as OpenCV
//! generates them ([`MarkerBits`]).
//!
//! In `chart.svg` every pen is one layer (`inkscape:label="N name"`, stroked in its colour at
//! its width) holding a hatch that fills its patch with overlapping lines, so a plotter or
//! the robot draws it; the markers are the first layer, hatched at [`MARKER_PEN_MM`] in black;
//! the names are text (printed by a printer; vpype reads no text). `chart.png` is the chart
//! filled flat, at [`PNG_PX_PER_MM`].

use std::path::Path;

use serde::Serialize;
use tiny_skia::{Color, Paint, Pixmap, Rect, Transform};

use crate::atomic::write_bytes;
use crate::color::hex;
use crate::draw::draw_text;
use crate::error::{CoreError, Result};
use crate::pen_file::{PenFile, PenSpec};
use crate::render::RgbImage;

/// The ArUco dictionary of the markers (OpenCV's name).
pub const ARUCO_DICTIONARY: &str = "DICT_4X4_50";
/// Marker ids at the top-left, top-right, bottom-right and bottom-left corners.
pub const MARKER_IDS: [u32; 4] = [0, 1, 2, 3];
/// Cells across a marker: 4 bits and a one-cell black border on each side.
pub const MARKER_CELLS: usize = 6;
/// Resolution of `chart.png`.
pub const PNG_PX_PER_MM: f64 = 10.0;
/// Width of the pen the SVG hatches the markers with, mm.
pub const MARKER_PEN_MM: f64 = 0.4;
/// Smallest patch side, mm: a pen file that needs smaller patches does not fit the paper.
pub const MIN_PATCH_MM: f64 = 6.0;
/// Largest patch side, mm.
const MAX_PATCH_MM: f64 = 25.0;
/// Longest name shown beside a patch, characters (longer ones are cut with "~").
const MAX_LABEL_CHARS: usize = 24;
/// Gap between a patch and its name, mm (the measurement looks at the paper just around a
/// patch, so the name keeps clear of it).
const LABEL_GAP_MM: f64 = 4.0;
/// Gap after a name and between rows, mm.
const CELL_GAP_MM: f64 = 5.0;
/// A character of the names is this many times the font size wide (monospace).
const CHAR_WIDTH: f64 = 0.6;

/// A marker's cells, row by row from the top, `true` where black.
pub type MarkerBits = [[bool; MARKER_CELLS]; MARKER_CELLS];

/// A rectangle on the sheet, mm (y down).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RectMm {
    pub x_mm: f64,
    pub y_mm: f64,
    pub w_mm: f64,
    pub h_mm: f64,
}

/// One marker: its id, its square and its corners in OpenCV's order (the marker's top-left,
/// top-right, bottom-right, bottom-left).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartMarker {
    pub id: u32,
    pub rect: RectMm,
    pub corners_mm: [[f64; 2]; 4],
}

/// One pen's patch and where its name is written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PenPatch {
    pub name: String,
    pub color: String,
    pub width_mm: f64,
    pub rect: RectMm,
    /// Baseline start of the name, mm.
    pub label_mm: [f64; 2],
}

/// Where everything lies on the chart of a pen file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChartLayout {
    pub paper_mm: [f64; 2],
    /// The paper's colour, `#rrggbb`.
    pub paper: String,
    pub dictionary: String,
    pub markers: Vec<ChartMarker>,
    pub pens: Vec<PenPatch>,
    /// The paper patches: first those of the grid's rows (named "paper" on the chart), then
    /// those between the markers.
    pub paper_patches: Vec<RectMm>,
    /// How many of `paper_patches` are the grid's.
    pub grid_paper_patches: usize,
    /// Font size of the names, mm.
    pub font_mm: f64,
}

/// A name as the chart shows it.
fn label(name: &str) -> String {
    if name.chars().count() <= MAX_LABEL_CHARS {
        name.to_string()
    } else {
        let mut s: String = name.chars().take(MAX_LABEL_CHARS - 1).collect();
        s.push('~');
        s
    }
}

/// The grid that fits `n` pens (plus a paper patch a row) into `w × h` mm: patch side,
/// font size, columns and rows; the largest patches that fit.
fn grid(n: usize, w: f64, h: f64, label_chars: usize) -> Option<(f64, f64, usize, usize)> {
    let steps = ((MAX_PATCH_MM - MIN_PATCH_MM) * 2.0).round() as usize;
    (0..=steps).find_map(|i| {
        let patch = MAX_PATCH_MM - i as f64 * 0.5;
        let font = (patch * 0.2).clamp(2.0, 3.5);
        let pitch_x = patch + LABEL_GAP_MM + label_chars as f64 * CHAR_WIDTH * font + CELL_GAP_MM;
        let pitch_y = patch + CELL_GAP_MM;
        let cols = ((w + CELL_GAP_MM) / pitch_x).floor() as usize;
        let rows = ((h + CELL_GAP_MM) / pitch_y).floor() as usize;
        (cols >= 2 && rows >= 1 && (cols - 1) * rows >= n).then_some((patch, font, cols, rows))
    })
}

/// The chart of `pens` on a sheet of `paper_mm` (width, height).
pub fn layout(pens: &PenFile, paper_mm: [f64; 2]) -> Result<ChartLayout> {
    let [w, h] = paper_mm;
    let cell = ((w.min(h) / 40.0 * 2.0).round() / 2.0).clamp(2.0, 6.0);
    let side = cell * MARKER_CELLS as f64;
    let margin = cell * 1.5;
    let at = |x: f64, y: f64| RectMm {
        x_mm: x,
        y_mm: y,
        w_mm: side,
        h_mm: side,
    };
    let squares = [
        at(margin, margin),
        at(w - margin - side, margin),
        at(w - margin - side, h - margin - side),
        at(margin, h - margin - side),
    ];
    let markers = MARKER_IDS
        .iter()
        .zip(squares)
        .map(|(&id, r)| ChartMarker {
            id,
            rect: r,
            corners_mm: [
                [r.x_mm, r.y_mm],
                [r.x_mm + side, r.y_mm],
                [r.x_mm + side, r.y_mm + side],
                [r.x_mm, r.y_mm + side],
            ],
        })
        .collect();
    // The grid between the marker rows, a quiet zone of two cells from the markers.
    let top = margin + side + 2.0 * cell;
    let (gw, gh) = (w - 2.0 * margin, h - 2.0 * top);
    let label_chars = pens
        .pen
        .iter()
        .map(|p| label(&p.name).chars().count())
        .chain(std::iter::once("paper".len()))
        .max()
        .unwrap_or(5);
    let n = pens.pen.len();
    let Some((patch, font, cols, rows)) = grid(n, gw, gh, label_chars) else {
        return Err(CoreError::param(
            "paper",
            format!(
                "{n} pens do not fit on a calibration chart of {w}x{h} mm (patches of at least {MIN_PATCH_MM} mm with their names); give a larger --paper"
            ),
        ));
    };
    let pitch_x = patch + LABEL_GAP_MM + label_chars as f64 * CHAR_WIDTH * font + CELL_GAP_MM;
    let pitch_y = patch + CELL_GAP_MM;
    // Rows used, centred vertically; each row's paper patch alternates first / last place.
    let rows_used = n.div_ceil(cols - 1).min(rows);
    let y0 = top + (gh - (rows_used as f64 * pitch_y - CELL_GAP_MM)) / 2.0;
    let x0 = margin + (gw - (cols as f64 * pitch_x - CELL_GAP_MM - LABEL_GAP_MM)) / 2.0;
    let square = |row: usize, col: usize| RectMm {
        x_mm: x0 + col as f64 * pitch_x,
        y_mm: y0 + row as f64 * pitch_y,
        w_mm: patch,
        h_mm: patch,
    };
    let mut patches = Vec::with_capacity(n);
    let mut paper_patches = Vec::new();
    let mut pens_left = pens.pen.iter();
    'rows: for row in 0..rows_used {
        let paper_col = if row % 2 == 0 { 0 } else { cols - 1 };
        paper_patches.push(square(row, paper_col));
        for col in (0..cols).filter(|&c| c != paper_col) {
            let Some(p) = pens_left.next() else {
                break 'rows;
            };
            let r = square(row, col);
            patches.push(PenPatch {
                name: p.name.clone(),
                color: hex(p.color),
                width_mm: p.width_mm,
                rect: r,
                label_mm: [
                    r.x_mm + patch + LABEL_GAP_MM,
                    r.y_mm + patch / 2.0 + font * 0.35,
                ],
            });
        }
    }
    let grid_paper_patches = paper_patches.len();
    // Paper patches in the strips between the markers, top and bottom.
    let strip_x0 = margin + side + 2.0 * cell;
    let strip_w = w - 2.0 * strip_x0;
    let per_strip = ((strip_w + side) / (2.0 * side)).floor().max(1.0) as usize;
    let step = strip_w / per_strip as f64;
    for y in [margin, h - margin - side] {
        for i in 0..per_strip {
            paper_patches.push(RectMm {
                x_mm: strip_x0 + step * (i as f64 + 0.5) - side / 2.0,
                y_mm: y,
                w_mm: side,
                h_mm: side,
            });
        }
    }
    Ok(ChartLayout {
        paper_mm,
        paper: hex(pens.paper_rgb()),
        dictionary: ARUCO_DICTIONARY.to_string(),
        markers,
        pens: patches,
        paper_patches,
        grid_paper_patches,
        font_mm: font,
    })
}

/// A path that fills `r` with a pen of `width_mm`: back-and-forth lines `0.8 × width_mm`
/// apart, the pen's edge on the rectangle's edge.
fn hatch(r: &RectMm, width_mm: f64) -> String {
    let half = (width_mm / 2.0).min(r.w_mm / 2.0).min(r.h_mm / 2.0);
    let (x0, x1) = (r.x_mm + half, r.x_mm + r.w_mm - half);
    let (ya, yb) = (r.y_mm + half, r.y_mm + r.h_mm - half);
    let lines = ((yb - ya) / (0.8 * width_mm)).ceil().max(0.0) as usize + 1;
    let step = if lines > 1 {
        (yb - ya) / (lines - 1) as f64
    } else {
        0.0
    };
    let mut d = format!("M{x0:.3} {ya:.3}");
    for i in 0..lines {
        let y = ya + step * i as f64;
        if i > 0 {
            d.push_str(&format!(" V{y:.3}"));
        }
        let x = if i % 2 == 0 { x1 } else { x0 };
        d.push_str(&format!(" H{x:.3}"));
    }
    d
}

/// The black cells of a marker as rectangles, one per run of black cells in a row.
fn marker_runs(m: &ChartMarker, bits: &MarkerBits) -> Vec<RectMm> {
    let cell = m.rect.w_mm / MARKER_CELLS as f64;
    let mut runs = Vec::new();
    for (row, cells) in bits.iter().enumerate() {
        let mut col = 0;
        while col < MARKER_CELLS {
            if !cells[col] {
                col += 1;
                continue;
            }
            let start = col;
            while col < MARKER_CELLS && cells[col] {
                col += 1;
            }
            runs.push(RectMm {
                x_mm: m.rect.x_mm + start as f64 * cell,
                y_mm: m.rect.y_mm + row as f64 * cell,
                w_mm: (col - start) as f64 * cell,
                h_mm: cell,
            });
        }
    }
    runs
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// `chart.svg`: the markers' layer, one hatched layer per pen, the names as text.
pub fn chart_svg(layout: &ChartLayout, bits: &[MarkerBits; 4]) -> String {
    let [w, h] = layout.paper_mm;
    let mut s = format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:inkscape=\"http://www.inkscape.org/namespaces/inkscape\" width=\"{w}mm\" height=\"{h}mm\" viewBox=\"0 0 {w} {h}\">\n"
    );
    s.push_str(&format!(
        "<desc>layered-depth calibration chart: {} pens, {} markers {:?} at the corners (top-left, top-right, bottom-right, bottom-left), paper {}</desc>\n",
        layout.pens.len(),
        layout.dictionary,
        MARKER_IDS,
        layout.paper
    ));
    s.push_str(&format!(
        "<g inkscape:groupmode=\"layer\" id=\"layer1\" inkscape:label=\"1 markers\" stroke=\"#000000\" stroke-width=\"{MARKER_PEN_MM}\" stroke-linecap=\"square\" fill=\"none\">\n"
    ));
    for (m, b) in layout.markers.iter().zip(bits) {
        for r in marker_runs(m, b) {
            s.push_str(&format!("<path d=\"{}\"/>\n", hatch(&r, MARKER_PEN_MM)));
        }
    }
    s.push_str("</g>\n");
    for (i, p) in layout.pens.iter().enumerate() {
        s.push_str(&format!(
            "<g inkscape:groupmode=\"layer\" id=\"layer{}\" inkscape:label=\"{} {}\" stroke=\"{}\" stroke-width=\"{}\" stroke-linecap=\"round\" fill=\"none\">\n<path d=\"{}\"/>\n</g>\n",
            i + 2,
            i + 2,
            xml_escape(&p.name),
            p.color,
            p.width_mm,
            hatch(&p.rect, p.width_mm)
        ));
    }
    s.push_str(&format!(
        "<g id=\"names\" font-family=\"monospace\" font-size=\"{:.2}\" fill=\"#202020\" stroke=\"none\">\n",
        layout.font_mm
    ));
    let paper_label = |r: &RectMm| {
        [
            r.x_mm + r.w_mm + LABEL_GAP_MM,
            r.y_mm + r.h_mm / 2.0 + layout.font_mm * 0.35,
        ]
    };
    let grid_paper = layout.paper_patches.iter().take(layout.grid_paper_patches);
    let labels = layout
        .pens
        .iter()
        .map(|p| (label(&p.name), p.label_mm))
        .chain(grid_paper.map(|r| ("paper".to_string(), paper_label(r))));
    for (text, [x, y]) in labels {
        s.push_str(&format!(
            "<text x=\"{x:.2}\" y=\"{y:.2}\">{}</text>\n",
            xml_escape(&text)
        ));
    }
    s.push_str("</g>\n</svg>\n");
    s
}

/// `chart.png`: how the chart should look, on its paper, at [`PNG_PX_PER_MM`].
pub fn chart_png(layout: &ChartLayout, bits: &[MarkerBits; 4], paper: [u8; 3]) -> Result<RgbImage> {
    let [w, h] = layout.paper_mm;
    let k = PNG_PX_PER_MM;
    let (wp, hp) = ((w * k).round() as u32, (h * k).round() as u32);
    let mut pixmap = Pixmap::new(wp, hp)
        .ok_or_else(|| CoreError::param("paper", format!("{w}x{h} mm is too large a chart")))?;
    let rgb = |c: [u8; 3]| Color::from_rgba8(c[0], c[1], c[2], 255);
    pixmap.fill(rgb(paper));
    let mut fill = |r: &RectMm, c: [u8; 3]| {
        let mut paint = Paint::default();
        paint.set_color(rgb(c));
        paint.anti_alias = false;
        if let Some(rect) = Rect::from_xywh(
            (r.x_mm * k) as f32,
            (r.y_mm * k) as f32,
            (r.w_mm * k) as f32,
            (r.h_mm * k) as f32,
        ) {
            pixmap.fill_rect(rect, &paint, Transform::identity(), None);
        }
    };
    for (m, b) in layout.markers.iter().zip(bits) {
        for r in marker_runs(m, b) {
            fill(&r, [0, 0, 0]);
        }
    }
    for p in &layout.pens {
        let c = crate::color::parse_color(&p.color).unwrap_or([0, 0, 0]);
        fill(&p.rect, c);
    }
    // Never wider than the SVG's monospace names the layout made room for.
    let scale = ((layout.font_mm * CHAR_WIDTH * k / 8.0).floor() as u32).max(1);
    let ink = Color::from_rgba8(32, 32, 32, 255);
    let glyph_h = 8.0 * scale as f32;
    let grid_paper = layout
        .paper_patches
        .iter()
        .take(layout.grid_paper_patches)
        .map(|r| {
            (
                "paper".to_string(),
                [r.x_mm + r.w_mm + LABEL_GAP_MM, r.y_mm + r.h_mm / 2.0],
            )
        });
    let names = layout
        .pens
        .iter()
        .map(|p| {
            (
                label(&p.name),
                [p.label_mm[0], p.rect.y_mm + p.rect.h_mm / 2.0],
            )
        })
        .chain(grid_paper);
    for (text, [x, y_mid]) in names {
        draw_text(
            &mut pixmap,
            &text,
            (x * k) as f32,
            (y_mid * k) as f32 - glyph_h / 2.0,
            scale,
            ink,
        );
    }
    Ok(RgbImage::from_pixmap(&pixmap))
}

/// Writes the chart of `layout` as `svg` and `png` (each atomically).
pub fn write_chart(
    layout: &ChartLayout,
    bits: &[MarkerBits; 4],
    paper: [u8; 3],
    svg: &Path,
    png: &Path,
) -> Result<()> {
    write_bytes(svg, chart_svg(layout, bits).as_bytes())?;
    crate::artifacts::write_png(&chart_png(layout, bits, paper)?, png)
}

/// The pen file with the colours measured on the chart (`measured[i]` for the file's pen
/// `i`) and the paper's, as TOML with a header saying where it came from.
pub fn measured_pen_file(
    pens: &PenFile,
    measured: &[[u8; 3]],
    paper: [u8; 3],
    header: &str,
) -> Result<String> {
    if measured.len() != pens.pen.len() {
        return Err(CoreError::param(
            "pens",
            format!(
                "{} colours measured for {} pens",
                measured.len(),
                pens.pen.len()
            ),
        ));
    }
    let file = PenFile {
        paper: Some(paper),
        pen: pens
            .pen
            .iter()
            .zip(measured)
            .map(|(p, &color)| PenSpec { color, ..p.clone() })
            .collect(),
    };
    let body = toml::to_string(&file)
        .map_err(|e| CoreError::param("pens", format!("cannot write the pen file: {e}")))?;
    let mut text: String = header.lines().map(|l| format!("# {l}\n")).collect();
    text.push('\n');
    text.push_str(&body);
    Ok(text)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn pens(n: usize) -> PenFile {
        let text: String = (0..n)
            .map(|i| {
                format!(
                    "[[pen]]\nname = \"pen {i} with a long name\"\ncolor = \"#{:02x}3020\"\nwidth_mm = 0.8\n",
                    (i * 10) % 256
                )
            })
            .collect();
        PenFile::parse(&format!("paper = \"#f8f4ec\"\n{text}"), "test").unwrap()
    }

    fn overlap(a: &RectMm, b: &RectMm) -> bool {
        a.x_mm < b.x_mm + b.w_mm
            && b.x_mm < a.x_mm + a.w_mm
            && a.y_mm < b.y_mm + b.h_mm
            && b.y_mm < a.y_mm + a.h_mm
    }

    fn inside(r: &RectMm, w: f64, h: f64) -> bool {
        r.x_mm >= 0.0 && r.y_mm >= 0.0 && r.x_mm + r.w_mm <= w && r.y_mm + r.h_mm <= h
    }

    #[test]
    fn patches_markers_and_paper_lie_apart_on_the_sheet() {
        for (n, paper) in [
            (1, [160.0, 200.0]),
            (12, [160.0, 200.0]),
            (40, [297.0, 420.0]),
        ] {
            let l = layout(&pens(n), paper).unwrap();
            assert_eq!(l.pens.len(), n);
            assert!(l.paper_patches.len() >= 4);
            let mut all: Vec<RectMm> = l.markers.iter().map(|m| m.rect).collect();
            all.extend(l.pens.iter().map(|p| p.rect));
            all.extend(l.paper_patches.iter().copied());
            for (i, a) in all.iter().enumerate() {
                assert!(inside(a, paper[0], paper[1]), "{n}: {a:?} off the sheet");
                for b in &all[i + 1..] {
                    assert!(!overlap(a, b), "{n}: {a:?} overlaps {b:?}");
                }
            }
            // Names start clear of their patch and end on the sheet.
            for p in &l.pens {
                assert!(p.label_mm[0] >= p.rect.x_mm + p.rect.w_mm + 3.0);
                let end = p.label_mm[0] + label(&p.name).len() as f64 * CHAR_WIDTH * l.font_mm;
                assert!(end <= paper[0], "{}: name runs off the sheet", p.name);
            }
            assert_eq!(
                l.markers[2].corners_mm[2],
                [
                    l.markers[2].rect.x_mm + l.markers[2].rect.w_mm,
                    l.markers[2].rect.y_mm + l.markers[2].rect.h_mm
                ]
            );
        }
    }

    #[test]
    fn too_many_pens_for_the_paper_are_refused_naming_the_paper() {
        let e = layout(&pens(200), [100.0, 100.0]).unwrap_err().to_string();
        assert!(
            e.contains("200 pens do not fit") && e.contains("100x100 mm"),
            "{e}"
        );
    }

    #[test]
    fn the_svg_has_a_layer_per_pen_and_the_png_its_colours() {
        let p = pens(3);
        let l = layout(&p, [160.0, 200.0]).unwrap();
        let mut bits = [[[false; MARKER_CELLS]; MARKER_CELLS]; 4];
        for b in &mut bits {
            b[0] = [true; MARKER_CELLS];
        }
        let svg = chart_svg(&l, &bits);
        assert_eq!(svg.matches("inkscape:groupmode=\"layer\"").count(), 4);
        assert!(svg.contains("inkscape:label=\"2 pen 0 with a long name\" stroke=\"#003020\""));
        let png = chart_png(&l, &bits, [248, 244, 236]).unwrap();
        assert_eq!((png.width_px, png.height_px), (1600, 2000));
        let centre = |r: &RectMm| {
            let (x, y) = (
                ((r.x_mm + r.w_mm / 2.0) * 10.0) as usize,
                ((r.y_mm + r.h_mm / 2.0) * 10.0) as usize,
            );
            let i = (y * png.width_px + x) * 3;
            [png.data[i], png.data[i + 1], png.data[i + 2]]
        };
        assert_eq!(centre(&l.pens[1].rect), [0x0a, 0x30, 0x20]);
        assert_eq!(centre(&l.paper_patches[0]), [248, 244, 236]);
        let m = &l.markers[0].rect;
        assert_eq!(
            centre(&RectMm {
                h_mm: m.h_mm / MARKER_CELLS as f64,
                ..*m
            }),
            [0, 0, 0]
        );
    }

    #[test]
    fn a_hatch_covers_its_rectangle_edge_to_edge() {
        let r = RectMm {
            x_mm: 10.0,
            y_mm: 20.0,
            w_mm: 10.0,
            h_mm: 5.0,
        };
        let d = hatch(&r, 1.0);
        assert!(d.starts_with("M10.500 20.500 H19.500"), "{d}");
        assert!(d.contains("V24.500"), "{d}");
        let lines = d.matches('H').count();
        assert!(
            (4.0 / (lines - 1) as f64) <= 0.8 + 1e-9,
            "{lines} lines: gaps wider than 0.8 of the pen"
        );
    }

    #[test]
    fn the_measured_file_reads_back_with_its_colours() {
        let p = pens(2);
        let text = measured_pen_file(
            &p,
            &[[1, 2, 3], [250, 251, 252]],
            [240, 238, 230],
            "measured from photo.jpg",
        )
        .unwrap();
        assert!(text.starts_with("# measured from photo.jpg\n"), "{text}");
        let back = PenFile::parse(&text, "measured").unwrap();
        assert_eq!(back.pen[0].color, [1, 2, 3]);
        assert_eq!(back.pen[1].name, p.pen[1].name);
        assert_eq!(back.paper, Some([240, 238, 230]));
        assert!(measured_pen_file(&p, &[[1, 2, 3]], [0; 3], "").is_err());
    }
}
