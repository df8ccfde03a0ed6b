//! The pens a user owns and the paper they draw on: a pen file (`pens.toml`) or one of
//! vpype's pen configurations, read into a [`PenFile`], and the rules every pen list keeps —
//! the one place they live (the CLI, the bindings and the plan's parameters all check
//! through [`PenFile::check`]).
//!
//! A pen file:
//!
//! ```toml
//! paper = "#f8f4ec"            # optional, white without it
//!
//! [[pen]]
//! name = "Stabilo 68/46 black"
//! color = "#1a1a1a"            # #rrggbb (or #rgb, rgb(r, g, b), a CSS colour name)
//! width_mm = 0.8
//! kind = "felt tip"            # optional, for the reader
//! ```
//!
//! A vpype pen configuration (`FILE.toml:NAME` reads `[pen_config.NAME]`, e.g. from
//! `~/.vpype.toml`): `layers = [{ layer_id = 1, name = "black", color = "black",
//! pen_width = "0.8mm" }, …]`, read as vpype reads it — a colour is any CSS colour, a
//! `pen_width` a number of CSS px (1/96 in) or a string with a unit (`"0.8mm"`, `"0.05in"`,
//! px, in, mm, cm, pt, pc, …); a layer without a name is named `layer N`. A layer without a
//! colour or a pen width is refused here (vpype allows it; a plan needs both).
//!
//! Rules: at least one pen and at most [`MAX_PENS`], unique non-empty names, every colour a
//! colour, every width in (0, [`MAX_PEN_WIDTH_MM`]] mm, no unknown key. A bad file is refused
//! with one message naming the file, the entry (`pen[3] "name"`, counted from 1 in file
//! order; `layer_id 3` for vpype) and the key.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::color::{hex, parse_color};
use crate::error::CoreError;
use crate::limits::{DEFAULT_MAX_TEXT_BYTES, read_text_bounded};

/// Most pens a pen file may list.
pub const MAX_PENS: usize = 256;
/// The broadest pen accepted, in mm (a wide marker).
pub const MAX_PEN_WIDTH_MM: f64 = 20.0;
/// The paper's colour when a pen file gives none.
pub const WHITE_PAPER: [u8; 3] = [255, 255, 255];

/// One pen: its name, colour and tip width.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PenSpec {
    pub name: String,
    #[serde(with = "hex_color")]
    pub color: [u8; 3],
    pub width_mm: f64,
    /// What kind of pen it is (fineliner, felt tip, marker, …), for the reader only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<String>,
}

/// The pens a user owns and the paper's colour: a pen file's contents, as a plan records
/// them in its parameters (`pens`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PenFile {
    /// The paper's colour; white when not given.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        with = "opt_hex_color"
    )]
    pub paper: Option<[u8; 3]>,
    /// The pens, in file order.
    pub pen: Vec<PenSpec>,
}

impl PenFile {
    /// The paper's colour.
    pub fn paper_rgb(&self) -> [u8; 3] {
        self.paper.unwrap_or(WHITE_PAPER)
    }

    /// The rules of a pen list; the message names the entry and the key that breaks one.
    pub fn check(&self) -> Result<(), String> {
        if self.pen.is_empty() {
            return Err("lists no pen (give [[pen]] entries with name, color and width_mm)".into());
        }
        too_many(self.pen.len())?;
        for (i, p) in self.pen.iter().enumerate() {
            let entry = pen_entry(i, &p.name);
            if p.name.trim().is_empty() {
                return Err(format!("{entry}: name is empty"));
            }
            if !(p.width_mm.is_finite() && p.width_mm > 0.0 && p.width_mm <= MAX_PEN_WIDTH_MM) {
                return Err(format!(
                    "{entry}: width_mm must be in (0, {MAX_PEN_WIDTH_MM}] mm, got {}",
                    p.width_mm
                ));
            }
            if let Some(j) = self.pen[..i].iter().position(|q| q.name == p.name) {
                return Err(format!(
                    "{entry}: name is also {}'s (names must be unique)",
                    pen_entry(j, &p.name)
                ));
            }
        }
        Ok(())
    }

    /// Reads `spec`: a pen file (`pens.toml`), or `FILE.toml:NAME` for vpype's pen
    /// configuration NAME in FILE; read bounded (see [`crate::limits`]) and checked.
    pub fn load(spec: &str) -> crate::Result<Self> {
        let whole = Path::new(spec);
        let (path, config) = match spec.rsplit_once(':') {
            Some((file, name)) if !whole.is_file() && Path::new(file).is_file() => {
                (Path::new(file), Some(name))
            }
            _ => (whole, None),
        };
        let origin = path.display().to_string();
        if !path.is_file() {
            return Err(refused(&origin, "no such file"));
        }
        let text = read_text_bounded(path, DEFAULT_MAX_TEXT_BYTES)
            .map_err(|e| refused(&origin, e.to_string()))?;
        match config {
            Some(name) => Self::parse_vpype(&text, &origin, name),
            None => Self::parse(&text, &origin),
        }
    }

    /// Parses a pen file's text; `origin` (the file) starts every message.
    pub fn parse(text: &str, origin: &str) -> crate::Result<Self> {
        parse_pens(text)
            .and_then(checked)
            .map_err(|e| refused(origin, e))
    }

    /// Parses vpype's pen configuration `config` out of a vpype configuration file's text.
    pub fn parse_vpype(text: &str, origin: &str, config: &str) -> crate::Result<Self> {
        parse_vpype(text, config)
            .and_then(checked)
            .map_err(|e| refused(origin, e))
    }
}

fn checked(file: PenFile) -> Result<PenFile, String> {
    file.check().map(|()| file)
}

/// The rule on the number of pens, before any is read.
fn too_many(count: usize) -> Result<(), String> {
    if count > MAX_PENS {
        Err(format!(
            "lists {count} pens, more than the {MAX_PENS} a plan may use"
        ))
    } else {
        Ok(())
    }
}

/// The error of a pen file that breaks a rule: `invalid parameter pens: FILE: reason`.
fn refused(origin: &str, reason: impl std::fmt::Display) -> CoreError {
    CoreError::param("pens", format!("{origin}: {reason}"))
}

/// How messages name a pen: `pen[3] "name"` (counted from 1).
fn pen_entry(i: usize, name: &str) -> String {
    if name.trim().is_empty() {
        format!("pen[{}]", i + 1)
    } else {
        format!("pen[{}] \"{name}\"", i + 1)
    }
}

/// A TOML document's tables, or the parser's message on one line.
fn toml_table(text: &str) -> Result<toml::Table, String> {
    text.parse::<toml::Table>().map_err(|e| {
        e.to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ")
    })
}

/// Refuses the first key of `table` not in `known`, naming it and `what` has.
fn known_keys(table: &toml::Table, known: &[&str], at: &str, what: &str) -> Result<(), String> {
    match table.keys().find(|k| !known.contains(&k.as_str())) {
        Some(k) => Err(format!("{at}unknown key '{k}' ({what})")),
        None => Ok(()),
    }
}

fn colour_at(v: &toml::Value, at: &str, key: &str) -> Result<[u8; 3], String> {
    let text = v
        .as_str()
        .ok_or_else(|| format!("{at}{key} must be a string like \"#1a2b3c\", got {v}"))?;
    parse_color(text).ok_or_else(|| {
        format!("{at}{key} '{text}' is not a colour (#rrggbb, #rgb, rgb(r, g, b) or a CSS name)")
    })
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn parse_pens(text: &str) -> Result<PenFile, String> {
    let table = toml_table(text)?;
    if table.contains_key("pen_config") {
        return Err(
            "has [pen_config.…] tables: give FILE:NAME to read one of vpype's pen configurations"
                .into(),
        );
    }
    known_keys(
        &table,
        &["paper", "pen"],
        "",
        "a pen file has paper and [[pen]]",
    )?;
    let paper = table
        .get("paper")
        .map(|v| colour_at(v, "", "paper"))
        .transpose()?;
    let Some(list) = table.get("pen") else {
        return Err("lists no pen (give [[pen]] entries with name, color and width_mm)".into());
    };
    let list = list
        .as_array()
        .ok_or("pen must be a list of [[pen]] tables")?;
    too_many(list.len())?;
    let mut pen = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let t = item
            .as_table()
            .ok_or_else(|| format!("{}: must be a [[pen]] table", pen_entry(i, "")))?;
        let name = t.get("name").and_then(toml::Value::as_str).unwrap_or("");
        let at = format!("{}: ", pen_entry(i, name));
        known_keys(
            t,
            &["name", "color", "width_mm", "kind"],
            &at,
            "a pen has name, color, width_mm and kind",
        )?;
        let get = |key: &str| t.get(key).ok_or_else(|| format!("{at}{key} is missing"));
        let name = get("name")?
            .as_str()
            .ok_or_else(|| format!("{at}name must be a string"))?;
        let color = colour_at(get("color")?, &at, "color")?;
        let width = get("width_mm")?;
        let width_mm = number(width)
            .ok_or_else(|| format!("{at}width_mm must be a number of mm, got {width}"))?;
        let kind = t
            .get("kind")
            .map(|k| {
                k.as_str()
                    .map(str::to_string)
                    .ok_or_else(|| format!("{at}kind must be a string"))
            })
            .transpose()?;
        pen.push(PenSpec {
            name: name.to_string(),
            color,
            width_mm,
            kind,
        });
    }
    Ok(PenFile { paper, pen })
}

/// vpype's lengths in CSS px (`vpype.utils.UNITS`).
const VPYPE_UNITS_PX: [(&str, f64); 12] = [
    ("px", 1.0),
    ("in", 96.0),
    ("inch", 96.0),
    ("ft", 1152.0),
    ("yd", 3456.0),
    ("mi", 6_082_560.0),
    ("mm", 96.0 / 25.4),
    ("cm", 96.0 / 2.54),
    ("m", 96.0 / 0.0254),
    ("km", 96.0 / 0.0000254),
    ("pc", 16.0),
    ("pt", 96.0 / 72.0),
];

/// A vpype length in mm, as `vpype.convert_length` reads it: a number is CSS px; a string
/// is a number (empty: 1) followed by a unit (empty: px), lower-cased, without inner spaces.
fn vpype_length_mm(v: &toml::Value) -> Option<f64> {
    let px = match v {
        toml::Value::String(s) => {
            let t = s.trim().to_ascii_lowercase();
            if t.is_empty() {
                return None;
            }
            let split = t
                .find(|c: char| !(c.is_ascii_digit() || matches!(c, '+' | '-' | '.' | 'e')))
                .unwrap_or(t.len());
            let (num, unit) = t.split_at(split);
            if !unit.chars().all(|c| c.is_ascii_lowercase()) {
                return None;
            }
            let n = if num.is_empty() {
                1.0
            } else {
                num.parse::<f64>().ok()?
            };
            let per = if unit.is_empty() {
                1.0
            } else {
                VPYPE_UNITS_PX.iter().find(|(u, _)| *u == unit)?.1
            };
            n * per
        }
        other => number(other)?,
    };
    Some(px * 25.4 / 96.0)
}

fn parse_vpype(text: &str, config: &str) -> Result<PenFile, String> {
    let table = toml_table(text)?;
    let configs = table
        .get("pen_config")
        .and_then(toml::Value::as_table)
        .ok_or_else(|| format!("has no [pen_config.{config}] (it has no pen_config at all)"))?;
    let Some(chosen) = configs.get(config).and_then(toml::Value::as_table) else {
        let names: Vec<&str> = configs.keys().map(String::as_str).collect();
        return Err(format!(
            "has no [pen_config.{config}] (it has: {})",
            names.join(", ")
        ));
    };
    let at_config = format!("pen_config.{config}: ");
    known_keys(
        chosen,
        &["layers"],
        &at_config,
        "a pen configuration has layers",
    )?;
    let layers = chosen
        .get("layers")
        .and_then(toml::Value::as_array)
        .ok_or_else(|| {
            format!("{at_config}layers is missing (a list of {{layer_id, name, color, pen_width}})")
        })?;
    too_many(layers.len())?;
    let mut pen = Vec::with_capacity(layers.len());
    let mut ids: Vec<i64> = Vec::new();
    for (i, layer) in layers.iter().enumerate() {
        let t = layer
            .as_table()
            .ok_or_else(|| format!("{at_config}layers[{}] must be a table", i + 1))?;
        let id = t
            .get("layer_id")
            .and_then(toml::Value::as_integer)
            .ok_or_else(|| {
                format!(
                    "{at_config}layers[{}]: layer_id is missing (an integer)",
                    i + 1
                )
            })?;
        let at = format!("{at_config}layer_id {id}: ");
        if ids.contains(&id) {
            return Err(format!("{at}layer_id is listed twice"));
        }
        ids.push(id);
        known_keys(
            t,
            &["layer_id", "name", "color", "pen_width"],
            &at,
            "a layer has layer_id, name, color and pen_width",
        )?;
        let name = match t.get("name") {
            Some(n) => n
                .as_str()
                .ok_or_else(|| format!("{at}name must be a string"))?
                .to_string(),
            None => format!("layer {id}"),
        };
        let color = t
            .get("color")
            .ok_or_else(|| format!("{at}color is missing (a plan needs every pen's colour)"))?;
        let color = colour_at(color, &at, "color")?;
        let width = t
            .get("pen_width")
            .ok_or_else(|| format!("{at}pen_width is missing (a plan needs every pen's width)"))?;
        let width_mm = vpype_length_mm(width).ok_or_else(|| {
            format!("{at}pen_width {width} is not a length (a number of px, or e.g. \"0.8mm\")")
        })?;
        pen.push(PenSpec {
            name,
            color,
            width_mm,
            kind: None,
        });
    }
    Ok(PenFile { paper: None, pen })
}

/// A colour as `"#rrggbb"` in a plan's parameters (any colour [`parse_color`] reads, read).
mod hex_color {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(rgb: &[u8; 3], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&super::hex(*rgb))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u8; 3], D::Error> {
        let text = String::deserialize(d)?;
        super::parse_color(&text)
            .ok_or_else(|| serde::de::Error::custom(format!("'{text}' is not a colour")))
    }
}

/// [`hex_color`] for an optional colour.
mod opt_hex_color {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(rgb: &Option<[u8; 3]>, s: S) -> Result<S::Ok, S::Error> {
        match rgb {
            Some(c) => s.serialize_str(&super::hex(*c)),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<[u8; 3]>, D::Error> {
        Option::<String>::deserialize(d)?
            .map(|text| {
                super::parse_color(&text)
                    .ok_or_else(|| serde::de::Error::custom(format!("'{text}' is not a colour")))
            })
            .transpose()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r##"
paper = "#f8f4ec"

[[pen]]
name = "black"
color = "#1a1a1a"
width_mm = 0.8
kind = "felt tip"

[[pen]]
name = "Stabilo 68/40 red"
color = "#e03020"
width_mm = 1
"##;

    fn err(text: &str) -> String {
        PenFile::parse(text, "mine.toml").unwrap_err().to_string()
    }

    #[test]
    fn a_pen_file_reads_and_round_trips_through_a_plans_parameters() {
        let f = PenFile::parse(GOOD, "mine.toml").unwrap();
        assert_eq!(f.paper_rgb(), [0xf8, 0xf4, 0xec]);
        assert_eq!(f.pen.len(), 2);
        assert_eq!(f.pen[0].kind.as_deref(), Some("felt tip"));
        assert_eq!(
            (f.pen[1].color, f.pen[1].width_mm),
            ([0xe0, 0x30, 0x20], 1.0)
        );
        let json = serde_json::to_value(&f).unwrap();
        assert_eq!(json["paper"], "#f8f4ec");
        assert_eq!(json["pen"][1]["color"], "#e03020");
        assert_eq!(serde_json::from_value::<PenFile>(json).unwrap(), f);
        let white = PenFile::parse(
            "[[pen]]\nname = \"a\"\ncolor = \"black\"\nwidth_mm = 0.5\n",
            "x",
        )
        .unwrap();
        assert_eq!(white.paper_rgb(), WHITE_PAPER);
    }

    #[test]
    fn every_broken_rule_names_the_file_the_entry_and_the_key() {
        let cases: Vec<(String, &[&str])> = vec![
            (
                GOOD.replace("width_mm = 1\n", "width_mm = 25\n"),
                &["pen[2] \"Stabilo 68/40 red\"", "width_mm", "(0, 20]"],
            ),
            (
                GOOD.replace("width_mm = 0.8", "width_mm = 0"),
                &["pen[1] \"black\"", "width_mm"],
            ),
            (
                GOOD.replace("width_mm = 0.8", "width_mm = \"thin\""),
                &["pen[1]", "width_mm", "number"],
            ),
            (
                GOOD.replace("color = \"#1a1a1a\"", "color = \"#1a1a1\""),
                &["pen[1] \"black\"", "color", "#1a1a1"],
            ),
            (
                GOOD.replace("color = \"#1a1a1a\"\n", ""),
                &["pen[1] \"black\"", "color is missing"],
            ),
            (
                GOOD.replace("name = \"black\"\n", ""),
                &["pen[1]", "name is missing"],
            ),
            (
                GOOD.replace("name = \"black\"", "name = \"Stabilo 68/40 red\""),
                &["pen[2]", "name", "pen[1]"],
            ),
            (
                GOOD.replace("kind = \"felt tip\"", "knd = \"felt tip\""),
                &["pen[1] \"black\"", "unknown key 'knd'"],
            ),
            (
                GOOD.replace("paper = \"#f8f4ec\"", "papr = \"#f8f4ec\""),
                &["unknown key 'papr'"],
            ),
            (
                GOOD.replace("paper = \"#f8f4ec\"", "paper = \"cream\""),
                &["paper", "cream"],
            ),
            ("paper = \"#ffffff\"\n".into(), &["no pen"]),
            ("[[pen\n".into(), &["TOML"]),
            (
                (0..257)
                    .map(|i| format!("[[pen]]\nname = \"p{i}\"\ncolor = \"#000\"\nwidth_mm = 1\n"))
                    .collect(),
                &["more than the 256"],
            ),
        ];
        for (text, wants) in cases {
            let e = err(&text);
            assert!(e.contains("mine.toml") && e.contains("pens"), "{e}");
            assert!(!e.contains('\n'), "one line: {e}");
            for w in wants {
                assert!(e.contains(w), "{w:?} missing from: {e}");
            }
        }
    }

    const VPYPE: &str = r##"
[pen_config.mine]
layers = [
    { layer_id = 1, name = "Stabilo 68/46 black", color = "black", pen_width = "0.8mm" },
    { layer_id = 2, color = "#e00", pen_width = 3 },
    { layer_id = 4, name = "salmon", color = "salmon", pen_width = "0.05in" },
]

[pen_config.cmyk]
layers = [{ layer_id = 1, name = "cyan", color = "cyan" }]
"##;

    #[test]
    fn vpype_pen_configurations_read_as_vpype_reads_them() {
        let f = PenFile::parse_vpype(VPYPE, "v.toml", "mine").unwrap();
        assert_eq!(f.paper_rgb(), WHITE_PAPER);
        let got: Vec<(&str, [u8; 3])> = f.pen.iter().map(|p| (p.name.as_str(), p.color)).collect();
        assert_eq!(
            got,
            [
                ("Stabilo 68/46 black", [0, 0, 0]),
                ("layer 2", [238, 0, 0]),
                ("salmon", [250, 128, 114])
            ]
        );
        // "0.8mm" is 0.8 mm, a bare 3 is 3 CSS px, "0.05in" 1.27 mm.
        let w: Vec<f64> = f.pen.iter().map(|p| p.width_mm).collect();
        assert!((w[0] - 0.8).abs() < 1e-12 && (w[1] - 3.0 * 25.4 / 96.0).abs() < 1e-12);
        assert!((w[2] - 1.27).abs() < 1e-12, "{w:?}");
        for (cfg, want) in [
            ("cmyk", "layer_id 1: pen_width is missing"),
            ("rgb", "has no [pen_config.rgb] (it has: cmyk, mine)"),
        ] {
            let e = PenFile::parse_vpype(VPYPE, "v.toml", cfg)
                .unwrap_err()
                .to_string();
            assert!(e.contains("v.toml") && e.contains(want), "{e}");
        }
        let bad = VPYPE.replace("pen_width = 3", "pen_width = \"3 furlongs\"");
        let e = PenFile::parse_vpype(&bad, "v.toml", "mine")
            .unwrap_err()
            .to_string();
        assert!(e.contains("layer_id 2") && e.contains("pen_width"), "{e}");
        let bad = VPYPE.replace("color = \"#e00\"", "colour = \"#e00\"");
        let e = PenFile::parse_vpype(&bad, "v.toml", "mine")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("layer_id 2") && e.contains("unknown key 'colour'"),
            "{e}"
        );
        // A pen file is told apart from a vpype configuration.
        assert!(err(VPYPE).contains("FILE:NAME"));
    }

    #[test]
    fn vpype_lengths_follow_convert_length() {
        let mm = |v: toml::Value| vpype_length_mm(&v);
        let s = |t: &str| toml::Value::String(t.into());
        assert_eq!(mm(s("0.8MM")).map(|v| (v * 1e9).round()), Some(0.8e9));
        assert_eq!(mm(s("mm")).map(|v| (v * 1e9).round()), Some(1e9));
        assert_eq!(mm(s("96")).map(|v| (v * 1e9).round()), Some(25.4e9));
        assert_eq!(
            mm(toml::Value::Integer(96)).map(|v| (v * 1e9).round()),
            Some(25.4e9)
        );
        assert_eq!(
            mm(s("1pt")).map(|v| (v * 1e9).round()),
            Some((25.4e9 / 72.0_f64).round())
        );
        for bad in ["1 mm", "1furlong", "", "1.2.3mm"] {
            // vpype refuses these too (an empty string, inner spaces, unknown units, bad numbers).
            assert!(mm(s(bad)).is_none(), "{bad}");
        }
    }

    #[test]
    fn files_are_loaded_by_path_or_by_path_and_configuration() {
        let dir = tempfile::tempdir().unwrap();
        let pens = dir.path().join("pens.toml");
        std::fs::write(&pens, GOOD).unwrap();
        let vp = dir.path().join("vpype.toml");
        std::fs::write(&vp, VPYPE).unwrap();
        assert_eq!(PenFile::load(pens.to_str().unwrap()).unwrap().pen.len(), 2);
        let spec = format!("{}:mine", vp.display());
        assert_eq!(PenFile::load(&spec).unwrap().pen.len(), 3);
        let missing = dir.path().join("nope.toml");
        let e = PenFile::load(missing.to_str().unwrap())
            .unwrap_err()
            .to_string();
        assert!(e.contains("nope.toml") && e.contains("no such file"), "{e}");
    }
}
