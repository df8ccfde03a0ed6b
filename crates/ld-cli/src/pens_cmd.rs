//! `ld-cli pens chart` and `ld-cli pens measure`: a pen file's calibration chart, and the
//! pen file written back with the colours measured from a photo of it.
//!
//! The chart's geometry and pictures are ld-core's (`ld_core::chart`); the ArUco markers'
//! bits and the vision are the perception sidecar's (`python -m ldcore.perception chart
//! markers|measure`), so that the markers are OpenCV's own. This module only strings them
//! together, writes the outputs (the chart through a staging folder, the measured file
//! atomically) and reports.

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use serde_json::json;

use ld_core::chart::{self, ChartLayout, MARKER_CELLS, MARKER_IDS, MarkerBits};
use ld_core::color::{hex, rgb_delta_e00};
use ld_core::params::DEFAULT_PAPER_MM;
use ld_core::pen_file::PenFile;
use ld_core::plotter::parse_size;
use ld_core::{CoreError, photo};

use crate::limit_args::LimitArgs;
use crate::outdir::Staging;
use crate::perception::{SidecarCall, SidecarFault, interpreter};
use crate::plan_cmd::expand_home;
use crate::{BadInput, print_json};

/// `ld-cli pens …`.
#[derive(Debug, Args)]
pub struct PensArgs {
    #[command(subcommand)]
    pub command: PensCommand,
}

/// The pens' subcommands.
#[derive(Debug, Subcommand)]
pub enum PensCommand {
    /// Write the calibration chart of a pen file: chart.svg (to plot or draw with the robot:
    /// a patch per pen, its name, paper patches, four ArUco markers) and chart.png.
    Chart(ChartArgs),
    /// Measure the pens' colours from a photo of their chart and write the pen file back
    /// with them (and the paper's).
    Measure(MeasureArgs),
}

/// Where the perception sidecar is and how long it may take.
#[derive(Debug, Args, Clone)]
pub struct SidecarArgs {
    /// Python interpreter with `ldcore` (default: $LD_PYTHON, the project's .venv, python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Give up on the sidecar after this many seconds.
    #[arg(long, default_value_t = 120.0)]
    pub sidecar_timeout_s: f64,
}

/// What both subcommands take: the paper, the sidecar, `--json`.
#[derive(Debug, Args)]
pub struct ChartOptions {
    /// The sheet the chart is drawn on, e.g. 160x200mm, 21x29.7cm (default: the cell's
    /// canvas, 160x200mm); `pens measure` needs the one `pens chart` was given.
    #[arg(long, value_name = "WxH")]
    pub paper: Option<String>,
    #[command(flatten)]
    pub sidecar: SidecarArgs,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `ld-cli pens chart PENS -o DIR`.
#[derive(Debug, Args)]
pub struct ChartArgs {
    /// The pen file: pens.toml, or FILE.toml:NAME for one of vpype's pen configurations.
    #[arg(value_name = "PENS")]
    pub pens: String,
    /// Output folder (chart.svg, chart.png).
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub options: ChartOptions,
}

/// `ld-cli pens measure PHOTO --pens PENS -o measured.toml`.
#[derive(Debug, Args)]
pub struct MeasureArgs {
    /// A photo of the chart: the whole sheet with its four corner markers.
    pub photo: PathBuf,
    /// The pen file the chart was made from.
    #[arg(long, value_name = "PENS")]
    pub pens: String,
    /// The pen file to write, with the measured colours.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub options: ChartOptions,
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// Runs `ld-cli pens …`.
pub fn run_pens(args: &PensArgs, interactive: bool) -> anyhow::Result<()> {
    match &args.command {
        PensCommand::Chart(a) => run_chart(a, interactive),
        PensCommand::Measure(a) => run_measure(a, interactive),
    }
}

/// The pen file and the chart's layout on the paper asked for.
fn pens_and_layout(spec: &str, paper: Option<&str>) -> anyhow::Result<(PenFile, ChartLayout)> {
    let pens = PenFile::load(&expand_home(spec))?;
    let paper_mm = match paper {
        Some(p) => {
            let (w, h) = parse_size(p).map_err(|e| match e {
                CoreError::InvalidParameter { reason, .. } => BadInput(format!("--paper {reason}")),
                other => BadInput(format!("--paper: {other}")),
            })?;
            [w, h]
        }
        None => DEFAULT_PAPER_MM,
    };
    let layout = chart::layout(&pens, paper_mm).map_err(|e| match e {
        CoreError::InvalidParameter { reason, .. } => BadInput(reason),
        other => BadInput(other.to_string()),
    })?;
    Ok((pens, layout))
}

fn sidecar<'a>(args: &SidecarArgs, spinner: &'a str) -> anyhow::Result<SidecarCall<'a>> {
    if !(args.sidecar_timeout_s.is_finite() && args.sidecar_timeout_s > 0.0) {
        return Err(BadInput(format!(
            "--sidecar-timeout-s must be positive, got {}",
            args.sidecar_timeout_s
        ))
        .into());
    }
    Ok(SidecarCall {
        python: interpreter(args.python.as_ref()),
        timeout_s: args.sidecar_timeout_s,
        spinner,
        bad_input: "",
        cleanup: None,
    })
}

/// The markers' bits as the sidecar's OpenCV makes them, checked for shape, ids and border.
fn marker_bits(args: &SidecarArgs, interactive: bool) -> anyhow::Result<[MarkerBits; 4]> {
    let argv: Vec<OsString> = ["chart", "markers", "--json"].map(OsString::from).into();
    let reply = sidecar(args, "markers")?.run(&argv, interactive)?;
    let broken = |why: &str| -> anyhow::Error {
        SidecarFault(format!("printed markers that cannot be drawn ({why})")).into()
    };
    if reply["dictionary"].as_str() != Some(chart::ARUCO_DICTIONARY) {
        return Err(broken("not of the dictionary DICT_4X4_50"));
    }
    let list = reply["markers"]
        .as_array()
        .ok_or_else(|| broken("no list"))?;
    let mut out = [[[false; MARKER_CELLS]; MARKER_CELLS]; 4];
    if list.len() != MARKER_IDS.len() {
        return Err(broken("not four markers"));
    }
    for ((m, want), bits) in list.iter().zip(MARKER_IDS).zip(&mut out) {
        if m["id"].as_u64() != Some(u64::from(want)) {
            return Err(broken("ids other than 0-3"));
        }
        let rows = m["bits"].as_array().ok_or_else(|| broken("no bits"))?;
        if rows.len() != MARKER_CELLS {
            return Err(broken("not 6 rows"));
        }
        for (r, row) in rows.iter().zip(bits.iter_mut()) {
            let cells = r.as_array().ok_or_else(|| broken("a row is no list"))?;
            if cells.len() != MARKER_CELLS {
                return Err(broken("not 6 cells a row"));
            }
            for (c, cell) in cells.iter().zip(row.iter_mut()) {
                *cell = match c.as_u64() {
                    Some(1) => true,
                    Some(0) => false,
                    _ => return Err(broken("cells other than 0 and 1")),
                };
            }
        }
        let edge = |i: usize| bits[0][i] && bits[5][i] && bits[i][0] && bits[i][5];
        if !(0..MARKER_CELLS).all(edge) {
            return Err(broken("no black border"));
        }
    }
    Ok(out)
}

fn run_chart(args: &ChartArgs, interactive: bool) -> anyhow::Result<()> {
    let (pens, layout) = pens_and_layout(&args.pens, args.options.paper.as_deref())?;
    let bits = marker_bits(&args.options.sidecar, interactive)?;
    let staging = Staging::new(&args.out)?;
    chart::write_chart(
        &layout,
        &bits,
        pens.paper_rgb(),
        &staging.path("chart.svg"),
        &staging.path("chart.png"),
    )?;
    staging.commit()?;
    let [w, h] = layout.paper_mm;
    let summary = json!({
        "chart_svg": args.out.join("chart.svg").display().to_string(),
        "chart_png": args.out.join("chart.png").display().to_string(),
        "pens": layout.pens.len(),
        "paper_mm": layout.paper_mm,
        "paper": layout.paper,
        "patch_mm": layout.pens.first().map_or(0.0, |p| p.rect.w_mm),
        "paper_patches": layout.paper_patches.len(),
        "markers": {"dictionary": layout.dictionary, "ids": MARKER_IDS,
                    "side_mm": layout.markers.first().map_or(0.0, |m| m.rect.w_mm)},
        "png_px_per_mm": chart::PNG_PX_PER_MM,
    });
    if args.options.json {
        print_json(&summary);
    } else {
        eprintln!(
            "chart of {} pens on {w}x{h} mm: {} and {}",
            layout.pens.len(),
            args.out.join("chart.svg").display(),
            args.out.join("chart.png").display()
        );
    }
    Ok(())
}

/// The sidecar's measurement: each pen's colour (in file order) and the paper's.
fn measured_colours(
    reply: &serde_json::Value,
    layout: &ChartLayout,
) -> anyhow::Result<(Vec<[u8; 3]>, [u8; 3])> {
    let broken = |why: String| -> anyhow::Error {
        SidecarFault(format!("printed a measurement that cannot be used ({why})")).into()
    };
    let rgb = |v: &serde_json::Value| -> Option<[u8; 3]> {
        let a = v.as_array()?;
        let c: Vec<u8> = a
            .iter()
            .map(|x| x.as_u64().and_then(|x| u8::try_from(x).ok()))
            .collect::<Option<_>>()?;
        c.try_into().ok()
    };
    let list = reply["pens"]
        .as_array()
        .ok_or_else(|| broken("no pens".into()))?;
    if list.len() != layout.pens.len() {
        return Err(broken(format!(
            "measured {} of the chart's {} pens",
            list.len(),
            layout.pens.len()
        )));
    }
    let pens = list
        .iter()
        .zip(&layout.pens)
        .map(|(m, p)| {
            if m["name"].as_str() != Some(p.name.as_str()) {
                return Err(broken(format!("pen {} out of order", p.name)));
            }
            rgb(&m["rgb"]).ok_or_else(|| broken(format!("no colour for {}", p.name)))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let paper = rgb(&reply["paper"]).ok_or_else(|| broken("no paper colour".into()))?;
    Ok((pens, paper))
}

fn run_measure(args: &MeasureArgs, interactive: bool) -> anyhow::Result<()> {
    let (pens, layout) = pens_and_layout(&args.pens, args.options.paper.as_deref())?;
    photo::check_photo(&args.photo, &args.limits.limits())?;
    if args.out.is_dir() {
        return Err(BadInput(format!(
            "output {} is a folder; give the pen file to write (e.g. measured.toml)",
            args.out.display()
        ))
        .into());
    }
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(BadInput(format!("folder {} does not exist", dir.display())).into());
    }
    let layout_file = tempfile::Builder::new()
        .prefix("ld-chart-layout-")
        .suffix(".json")
        .tempfile()
        .context("a temporary file for the chart's layout")?;
    serde_json::to_writer(layout_file.as_file(), &layout).context("writing the chart's layout")?;
    let argv: Vec<OsString> = vec![
        "chart".into(),
        "measure".into(),
        args.photo.clone().into(),
        "--layout".into(),
        layout_file.path().into(),
        "--json".into(),
        "--quiet".into(),
    ];
    let reply = sidecar(&args.options.sidecar, "measuring")?.run(&argv, interactive)?;
    let (measured, paper) = measured_colours(&reply, &layout)?;
    let photo_name = file_name(&args.photo);
    let header = format!(
        "The pens of {} with the colours measured from {photo_name}, a photo of their calibration\nchart (ld-cli pens measure). The photo was white balanced so that its paper is the paper below.",
        file_name(Path::new(&args.pens))
    );
    let text = chart::measured_pen_file(&pens, &measured, paper, &header)?;
    ld_core::atomic::write_bytes(&args.out, text.as_bytes())?;
    let rows: Vec<serde_json::Value> = pens
        .pen
        .iter()
        .zip(&measured)
        .map(|(p, &m)| {
            json!({"name": p.name, "nominal": hex(p.color), "measured": hex(m),
                   "delta_e00": round2(rgb_delta_e00(p.color, m))})
        })
        .collect();
    let max_de = rows
        .iter()
        .filter_map(|r| r["delta_e00"].as_f64())
        .fold(0.0, f64::max);
    let summary = json!({
        "measured": args.out.display().to_string(),
        "pens": rows,
        "max_delta_e00": max_de,
        "paper": hex(paper),
        "paper_photo": reply["paper_photo"],
        "markers": reply["markers"],
        "reprojection_px": reply["reprojection_px"],
    });
    if args.options.json {
        print_json(&summary);
    } else {
        for r in &rows {
            eprintln!(
                "{}: {} (file {}, ΔE00 {})",
                r["name"].as_str().unwrap_or(""),
                r["measured"].as_str().unwrap_or(""),
                r["nominal"].as_str().unwrap_or(""),
                r["delta_e00"]
            );
        }
        eprintln!("wrote {} ({} pens)", args.out.display(), rows.len());
    }
    Ok(())
}

fn file_name(p: &Path) -> String {
    p.file_name().map_or_else(
        || p.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    )
}

fn round2(x: f64) -> f64 {
    (x * 100.0).round() / 100.0
}
