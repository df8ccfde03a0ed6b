//! run.mcap's per-arm stroke record, `/run/stroke_arm` (contract 4): which arm drew each
//! stroke and when, one JSON message per stroke at its planned start. [`logged_stroke_arms`]
//! reads it back, so that each arm's actual order can be evaluated (`ld-cli eval RUN/run.mcap`).

use std::collections::BTreeMap;
use std::fmt;
use std::io::{Seek, Write};

use ld_kin::{PerArm, Side};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SchedError};
use crate::scheduler::Schedule;

use super::encode::werr;

/// The topic of the per-arm stroke record.
pub const STROKE_ARM_TOPIC: &str = "/run/stroke_arm";

/// The JSON Schema of a `/run/stroke_arm` message.
pub const STROKE_ARM_SCHEMA: &str = r#"{"title":"ld.StrokeArm","type":"object","properties":{"index":{"type":"integer","minimum":0},"arm":{"type":"string","enum":["left","right"]},"start_s":{"type":"number"},"end_s":{"type":"number"}},"required":["index","arm","start_s","end_s"]}"#;

/// One `/run/stroke_arm` message: stroke `index` of the plan drawn by `arm` from `start_s` to
/// `end_s` (s from the start of the run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrokeArm {
    /// The stroke's index in the plan.
    pub index: usize,
    /// `left` or `right`.
    pub arm: String,
    /// When its drawing motion starts (s).
    pub start_s: f64,
    /// When it ends (s).
    pub end_s: f64,
}

/// Adds the `/run/stroke_arm` channel (JSON, [`STROKE_ARM_SCHEMA`]) to `w`.
pub(super) fn add_stroke_arm_channel<W: Write + Seek>(w: &mut mcap::Writer<W>) -> Result<u16> {
    let sid = w
        .add_schema("ld.StrokeArm", "jsonschema", STROKE_ARM_SCHEMA.as_bytes())
        .map_err(werr)?;
    w.add_channel(sid, STROKE_ARM_TOPIC, "json", &BTreeMap::new())
        .map_err(werr)
}

/// The message of stroke `i` of `schedule`, `None` past its strokes.
pub(super) fn stroke_arm(schedule: &Schedule, i: usize) -> Option<StrokeArm> {
    let a = schedule.assignments.get(i)?;
    let t = schedule.stroke_times_s.get(i)?;
    Some(StrokeArm {
        index: i,
        arm: a.side.name().to_string(),
        start_s: t.start_s,
        end_s: t.end_s,
    })
}

/// The strokes each arm drew, in the order it drew them (by start, then index), as the
/// `/run/stroke_arm` messages of the MCAP file `mcap_bytes` record them; `None` if it has no
/// such record (a plan.mcap, or not MCAP).
pub fn logged_stroke_arms(mcap_bytes: &[u8]) -> Result<Option<PerArm<Vec<usize>>>> {
    if !mcap_bytes.starts_with(b"\x89MCAP") {
        return Ok(None);
    }
    let bad = |e: &dyn fmt::Display| SchedError::Plan {
        reason: format!("{STROKE_ARM_TOPIC}: {e}"),
    };
    let mut logged: PerArm<Vec<(f64, usize)>> = PerArm::default();
    let mut any = false;
    for msg in mcap::MessageStream::new(mcap_bytes).map_err(|e| bad(&e))? {
        let msg = msg.map_err(|e| bad(&e))?;
        if msg.channel.topic != STROKE_ARM_TOPIC {
            continue;
        }
        any = true;
        let m: StrokeArm = serde_json::from_slice(&msg.data).map_err(|e| bad(&e))?;
        let side = Side::BOTH
            .into_iter()
            .find(|s| s.name() == m.arm)
            .ok_or_else(|| bad(&format_args!("arm {:?} is neither left nor right", m.arm)))?;
        logged[side].push((m.start_s, m.index));
    }
    if !any {
        return Ok(None);
    }
    Ok(Some(logged.map(|mut v| {
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v.into_iter().map(|(_, i)| i).collect()
    })))
}
