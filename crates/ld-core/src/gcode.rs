//! G-code for GRBL and Marlin pen plotters. Pen lifting, dwell, feed rates and the pen-change
//! pause come from a profile: a TOML data file (three built in, under `profiles/`) that users
//! copy and edit.

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{CoreError, Result};
use crate::plan::Plan;
use crate::plotter::{Motion, PaperFit, hex};

/// Built-in profiles: (name, TOML text).
pub const BUILTIN_PROFILES: [(&str, &str); 3] = [
    ("grbl-servo", include_str!("../profiles/grbl-servo.toml")),
    ("grbl-z", include_str!("../profiles/grbl-z.toml")),
    ("marlin", include_str!("../profiles/marlin.toml")),
];

/// Direction of the machine's Y axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum YAxis {
    /// Y grows away from the operator (origin bottom-left): the G-code convention.
    Up,
    /// Y grows downwards, as in the image.
    Down,
}

/// A G-code profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    #[serde(default)]
    pub header: Vec<String>,
    #[serde(default)]
    pub footer: Vec<String>,
    pub pen_up: Vec<String>,
    pub pen_down: Vec<String>,
    /// Dwell command template: `{s}` seconds or `{ms}` milliseconds.
    #[serde(default = "default_dwell")]
    pub dwell: String,
    /// Dwell after each pen move (0 = none).
    #[serde(default)]
    pub dwell_s: f64,
    /// Travel move command (`G0`, or `G1` with the travel feed).
    #[serde(default = "default_travel")]
    pub travel: String,
    pub draw_feed_mm_min: f64,
    pub travel_feed_mm_min: f64,
    pub y_axis: YAxis,
    /// Lines at each pen change: `{n}` pen number (its colour's in a plan of one width, else
    /// its place in the plan's pen list), `{name}` the pen's name (a plan drawn with the
    /// user's pens; its colour's `#rrggbb` otherwise), `{hex}` colour, `{rgb}` r,g,b.
    pub pen_change: Vec<String>,
    /// Time a pen change takes, for the estimate.
    #[serde(default)]
    pub pen_change_s: f64,
    /// Time of one pen lift or lowering besides the dwell (e.g. Z travel), for the estimate.
    #[serde(default)]
    pub pen_move_s: f64,
}

fn default_dwell() -> String {
    "G4 P{s}".into()
}

fn default_travel() -> String {
    "G0".into()
}

impl Profile {
    /// A built-in profile by name, or a profile file by path.
    pub fn load(name_or_path: &str) -> Result<Self> {
        if let Some((_, text)) = BUILTIN_PROFILES.iter().find(|(n, _)| *n == name_or_path) {
            return Self::parse(text, name_or_path);
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<&str> = BUILTIN_PROFILES.iter().map(|(n, _)| *n).collect();
            return Err(CoreError::param(
                "profile",
                format!(
                    "'{name_or_path}' is neither a built-in profile ({}) nor a file",
                    names.join(", ")
                ),
            ));
        }
        let text = crate::limits::read_text_bounded(path, crate::limits::DEFAULT_MAX_TEXT_BYTES)
            .map_err(|e| CoreError::param("profile", format!("{}: {e}", path.display())))?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Parses a profile; errors name the key or line.
    pub fn parse(text: &str, origin: &str) -> Result<Self> {
        let p: Profile = toml::from_str(text).map_err(|e| {
            CoreError::param(
                "profile",
                format!("{origin}: {}", e.to_string().replace('\n', " ").trim()),
            )
        })?;
        for (key, v) in [
            ("draw_feed_mm_min", p.draw_feed_mm_min),
            ("travel_feed_mm_min", p.travel_feed_mm_min),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CoreError::param(
                    "profile",
                    format!("{origin}: {key} must be positive, got {v}"),
                ));
            }
        }
        for (key, v) in [
            ("dwell_s", p.dwell_s),
            ("pen_change_s", p.pen_change_s),
            ("pen_move_s", p.pen_move_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(CoreError::param(
                    "profile",
                    format!("{origin}: {key} must be >= 0, got {v}"),
                ));
            }
        }
        if p.pen_up.is_empty() || p.pen_down.is_empty() {
            return Err(CoreError::param(
                "profile",
                format!("{origin}: pen_up and pen_down need at least one line"),
            ));
        }
        Ok(p)
    }

    /// The motion figures of this profile, for time estimates.
    pub fn motion(&self) -> Motion {
        Motion {
            draw_mm_s: self.draw_feed_mm_min / 60.0,
            travel_mm_s: self.travel_feed_mm_min / 60.0,
            pen_cycle_s: 2.0 * (self.dwell_s + self.pen_move_s),
            pen_change_s: self.pen_change_s,
        }
    }
}

fn num(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// What a G-code export holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GcodeSummary {
    pub profile: String,
    pub strokes: usize,
    pub pen_changes: usize,
    pub lines: usize,
}

/// Writes G-code drawing the strokes of `plan` in `order` (indices into the plan).
pub fn plan_to_gcode(
    plan: &Plan,
    fit: &PaperFit,
    profile: &Profile,
    order: &[usize],
) -> (String, GcodeSummary) {
    let mut g = String::new();
    let line = |g: &mut String, l: &str| {
        g.push_str(l);
        g.push('\n');
    };
    let dwell = |g: &mut String| {
        if profile.dwell_s > 0.0 {
            let cmd = profile
                .dwell
                .replace("{s}", &num(profile.dwell_s))
                .replace("{ms}", &format!("{}", (profile.dwell_s * 1000.0).round()));
            line(g, &cmd);
        }
    };
    let xy = |p: [f32; 2]| {
        let (x, y) = fit.to_mm(p);
        let y = match profile.y_axis {
            YAxis::Up => fit.paper_height_mm - y,
            YAxis::Down => y,
        };
        format!("X{} Y{}", num(x), num(y))
    };
    let _ = writeln!(
        g,
        "; layered-depth plan: {} strokes, {} colours, profile {}",
        plan.strokes.len(),
        plan.meta.palette.len(),
        profile.name
    );
    let _ = writeln!(
        g,
        "; paper {} x {} mm, {} mm per canvas px",
        num(fit.paper_width_mm),
        num(fit.paper_height_mm),
        fit.mm_per_px
    );
    for h in &profile.header {
        line(&mut g, h);
    }
    let mut pen: Option<usize> = None;
    let mut changes = 0;
    let pens = plan.pen_indices();
    let listed = plan.pens();
    let several_widths = !plan.meta.pens.is_empty();
    for (n, &i) in order.iter().enumerate() {
        let s = &plan.strokes[i];
        if pen != Some(pens[i]) {
            let rgb = plan.meta.palette.get(s.color).copied().unwrap_or([0, 0, 0]);
            let own = listed
                .get(pens[i])
                .and_then(|p| p.name.clone().zip(p.width_mm));
            let name = own
                .as_ref()
                .map_or_else(|| hex(rgb), |(name, _)| name.clone());
            if let Some((name, width_mm)) = &own {
                let _ = writeln!(
                    g,
                    "; pen {} {name} {} {} mm",
                    pens[i] + 1,
                    hex(rgb),
                    num(*width_mm)
                );
            } else if several_widths {
                let w = f64::from(s.width_px) * fit.mm_per_px;
                let _ = writeln!(g, "; pen {} {} {} mm", pens[i] + 1, hex(rgb), num(w));
            } else {
                let _ = writeln!(g, "; pen {} {}", pens[i] + 1, hex(rgb));
            }
            if pen.is_some() {
                changes += 1;
                for l in &profile.pen_change {
                    let l = l
                        .replace("{n}", &(pens[i] + 1).to_string())
                        .replace("{name}", &name)
                        .replace("{hex}", &hex(rgb))
                        .replace("{rgb}", &format!("{},{},{}", rgb[0], rgb[1], rgb[2]));
                    line(&mut g, &l);
                }
            }
            pen = Some(pens[i]);
        }
        let Some(&first) = s.points.first() else {
            continue;
        };
        let _ = writeln!(g, "; stroke {} ({}/{})", s.index, n + 1, order.len());
        let _ = writeln!(g, "{} {}", profile.travel, xy(first));
        for l in &profile.pen_down {
            line(&mut g, l);
        }
        dwell(&mut g);
        let _ = writeln!(g, "G1 {} F{}", xy(first), num(profile.draw_feed_mm_min));
        for p in &s.points[1..] {
            let _ = writeln!(g, "G1 {}", xy(*p));
        }
        for l in &profile.pen_up {
            line(&mut g, l);
        }
        dwell(&mut g);
    }
    for f in &profile.footer {
        line(&mut g, f);
    }
    let lines = g.lines().count();
    (
        g,
        GcodeSummary {
            profile: profile.name.clone(),
            strokes: order.len(),
            pen_changes: changes,
            lines,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_profiles_parse() {
        for (name, _) in BUILTIN_PROFILES {
            let p = Profile::load(name).unwrap();
            assert_eq!(p.name, name);
            assert!(p.motion().draw_mm_s > 0.0);
        }
        let marlin = Profile::load("marlin").unwrap();
        assert_eq!(marlin.dwell, "G4 P{ms}");
    }

    #[test]
    fn bad_profiles_name_the_problem() {
        let err = Profile::load("plotter-9000").unwrap_err().to_string();
        assert!(err.contains("grbl-servo"), "{err}");
        let text = BUILTIN_PROFILES[0]
            .1
            .replace("draw_feed_mm_min = 3000", "draw_feed_mm_min = \"fast\"");
        let err = Profile::parse(&text, "mine.toml").unwrap_err().to_string();
        assert!(
            err.contains("mine.toml") && err.contains("draw_feed_mm_min"),
            "{err}"
        );
        let text = format!("{}\nspeed = 3\n", BUILTIN_PROFILES[0].1);
        let err = Profile::parse(&text, "mine.toml").unwrap_err().to_string();
        assert!(err.contains("speed"), "{err}");
        let text = BUILTIN_PROFILES[0]
            .1
            .replace("draw_feed_mm_min = 3000", "draw_feed_mm_min = -1");
        assert!(
            Profile::parse(&text, "x")
                .unwrap_err()
                .to_string()
                .contains("must be positive")
        );
    }
}
