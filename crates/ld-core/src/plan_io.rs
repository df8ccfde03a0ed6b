//! Plan I/O (contract 2): the canonical MCAP form (JSON messages with JSON Schema on
//! `/plan/meta` and `/plan/stroke`) and the JSON export.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use serde_json::json;

use crate::atomic::write_bytes;
use crate::error::{CoreError, Result};
use crate::limits::{Limits, check_count, read_file_bounded};
use crate::mcap_fields::check_record_fields;
use crate::plan::{PLAN_VERSION, Plan, PlanMeta, Stroke};

/// Topic of the plan's one meta message.
pub const META_TOPIC: &str = "/plan/meta";
/// Topic of the strokes, one message each, in drawing order.
pub const STROKE_TOPIC: &str = "/plan/stroke";

fn meta_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "layered_depth.PlanMeta",
        "type": "object",
        "required": ["version", "canvas", "palette", "n", "k", "seed", "order", "parameters", "scene"],
        "properties": {
            "version": {"type": "integer", "const": PLAN_VERSION},
            "canvas": {"type": "object", "properties": {"width_px": {"type": "integer"}, "height_px": {"type": "integer"}}},
            "palette": {"type": "array", "items": {"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 255}, "minItems": 3, "maxItems": 3}},
            "n": {"type": "integer", "minimum": 1},
            "k": {"type": ["integer", "null"]},
            "seed": {"type": "integer"},
            "order": {"type": "string", "enum": ["layered", "interleaved", "random", "scanline", "coarse-to-fine"]},
            "parameters": {"type": "object"},
            "scene": {"type": "object"},
            "predictions": {"type": "array"}
        }
    })
}

fn stroke_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "layered_depth.Stroke",
        "type": "object",
        "required": ["index", "points", "width_px", "color", "segment", "frame", "depth_bin"],
        "properties": {
            "index": {"type": "integer", "description": "position in drawing order"},
            "points": {"type": "array", "description": "polyline [[x, y], ...] in canvas px, y down",
                       "items": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}},
            "width_px": {"type": "number"},
            "color": {"type": "integer", "description": "palette index"},
            "rgb": {"type": "array", "items": {"type": "integer"}},
            "segment": {"type": "integer"},
            "frame": {"type": "integer"},
            "depth_bin": {"type": "integer"}
        }
    })
}

fn mcap_err(path: &Path) -> impl Fn(mcap::McapError) -> std::io::Error + '_ {
    move |e| std::io::Error::other(format!("{}: {e}", path.display()))
}

/// Encodes a plan as MCAP bytes. `stroke_time_ns` gives each stroke's log time (the order
/// index when unscheduled).
pub fn plan_to_mcap_bytes(
    plan: &Plan,
    stroke_time_ns: &dyn Fn(usize) -> u64,
) -> std::io::Result<Vec<u8>> {
    let path = Path::new("plan.mcap");
    let err = mcap_err(path);
    let mut buf = Cursor::new(Vec::new());
    {
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("layered-depth");
        let mut w = mcap::Writer::with_options(&mut buf, opts).map_err(&err)?;
        let meta_schema = serde_json::to_vec(&meta_schema()).map_err(std::io::Error::other)?;
        let stroke_schema = serde_json::to_vec(&stroke_schema()).map_err(std::io::Error::other)?;
        let ms = w
            .add_schema("layered_depth.PlanMeta", "jsonschema", &meta_schema)
            .map_err(&err)?;
        let ss = w
            .add_schema("layered_depth.Stroke", "jsonschema", &stroke_schema)
            .map_err(&err)?;
        let no_meta = BTreeMap::new();
        let mc = w
            .add_channel(ms, META_TOPIC, "json", &no_meta)
            .map_err(&err)?;
        let sc = w
            .add_channel(ss, STROKE_TOPIC, "json", &no_meta)
            .map_err(&err)?;
        let meta = serde_json::to_vec(&plan.meta).map_err(std::io::Error::other)?;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: mc,
                sequence: 0,
                log_time: 0,
                publish_time: 0,
            },
            &meta,
        )
        .map_err(&err)?;
        for s in &plan.strokes {
            let t = stroke_time_ns(s.index);
            let data = serde_json::to_vec(s).map_err(std::io::Error::other)?;
            let header = mcap::records::MessageHeader {
                channel_id: sc,
                sequence: s.index as u32,
                log_time: t,
                publish_time: t,
            };
            w.write_to_known_channel(&header, &data).map_err(&err)?;
        }
        w.finish().map_err(&err)?;
    }
    Ok(buf.into_inner())
}

/// Writes `plan.mcap` (atomically).
pub fn write_plan_mcap(plan: &Plan, path: &Path) -> Result<()> {
    let bytes = plan_to_mcap_bytes(plan, &|i| i as u64).map_err(|e| CoreError::write(path, e))?;
    write_bytes(path, &bytes)
}

/// Writes `plan.json` (atomically): `{"meta": …, "strokes": […]}`.
pub fn write_plan_json(plan: &Plan, path: &Path) -> Result<()> {
    let bytes = serde_json::to_vec(plan).map_err(|e| CoreError::write(path, e))?;
    write_bytes(path, &bytes)
}

/// Reads a plan from MCAP bytes (contract 2) within the default [`Limits`].
pub fn plan_from_mcap_bytes(bytes: &[u8], path: &Path) -> Result<Plan> {
    plan_from_mcap_bytes_within(bytes, path, &Limits::default())
}

/// Reads a plan from MCAP bytes (contract 2), stopping as soon as it exceeds `limits`.
pub fn plan_from_mcap_bytes_within(bytes: &[u8], path: &Path, limits: &Limits) -> Result<Plan> {
    let bad = |reason: String| CoreError::PlanInvalid {
        path: path.to_path_buf(),
        reason,
    };
    let mut meta: Option<PlanMeta> = None;
    let mut strokes: Vec<Stroke> = Vec::new();
    let mut points = 0u64;
    check_mcap_records(bytes, limits).map_err(bad)?;
    let stream =
        mcap::MessageStream::new(bytes).map_err(|e| bad(format!("not an MCAP file ({e})")))?;
    for msg in stream {
        let msg = msg.map_err(|e| bad(format!("corrupt MCAP ({e})")))?;
        let data: Cow<'_, [u8]> = msg.data;
        match msg.channel.topic.as_str() {
            META_TOPIC => {
                if meta.is_some() {
                    return Err(bad(format!("more than one {META_TOPIC} message")));
                }
                let value: serde_json::Value =
                    serde_json::from_slice(&data).map_err(|e| bad(format!("{META_TOPIC}: {e}")))?;
                let version = value.get("version").and_then(serde_json::Value::as_u64);
                if version != Some(u64::from(PLAN_VERSION)) {
                    return Err(bad(format!(
                        "{META_TOPIC}: version {version:?} is not supported (expected {PLAN_VERSION})"
                    )));
                }
                meta = Some(
                    serde_json::from_value(value).map_err(|e| bad(format!("{META_TOPIC}: {e}")))?,
                );
            }
            STROKE_TOPIC => {
                let stroke: Stroke = serde_json::from_slice(&data)
                    .map_err(|e| bad(format!("{STROKE_TOPIC}: {e}")))?;
                points += stroke.points.len() as u64;
                check_count("strokes", strokes.len() as u64 + 1, limits.max_strokes)
                    .map_err(bad)?;
                check_count("points", points, limits.max_points).map_err(bad)?;
                strokes.push(stroke);
            }
            _ => {}
        }
    }
    let meta = meta.ok_or_else(|| bad(format!("no {META_TOPIC} message")))?;
    strokes.sort_by_key(|s| s.index);
    checked(Plan { meta, strokes }, limits).map_err(bad)
}

/// Walks the top-level records of an MCAP file before the mcap crate reads it: each record
/// must fit in the file, and its length-prefixed fields in it ([`crate::mcap_fields`]), and each chunk must declare at most `limits.max_plan_bytes` of
/// records (the reader would otherwise allocate what a chunk declares, or overflow on a
/// record length near 2^64).
fn check_mcap_records(bytes: &[u8], limits: &Limits) -> std::result::Result<(), String> {
    const MAGIC: &[u8] = b"\x89MCAP0\r\n";
    const OP_FOOTER: u8 = 0x02;
    const OP_CHUNK: u8 = 0x06;
    let Some(mut rest) = bytes.strip_prefix(MAGIC) else {
        return Err("not an MCAP file (no magic)".into());
    };
    let u64_at = |b: &[u8], at: usize| -> Option<u64> {
        Some(u64::from_le_bytes(b.get(at..at + 8)?.try_into().ok()?))
    };
    while !rest.is_empty() {
        let (Some(&op), Some(len)) = (rest.first(), u64_at(rest, 1)) else {
            return Err("corrupt MCAP (a record header is cut off)".into());
        };
        let body_len = usize::try_from(len)
            .ok()
            .filter(|&n| n <= rest.len() - 9)
            .ok_or_else(|| {
                format!(
                    "corrupt MCAP (record 0x{op:02x} declares {len} bytes, the file has {} left)",
                    rest.len() - 9
                )
            })?;
        let body = &rest[9..9 + body_len];
        check_record_fields(op, body)?;
        if op == OP_CHUNK {
            // message start and end times, then the uncompressed size.
            let size = u64_at(body, 16).ok_or("corrupt MCAP (a chunk header is cut off)")?;
            if size > limits.max_plan_bytes {
                return Err(format!(
                    "a chunk declares {size} bytes of records, over the limit of {} bytes",
                    limits.max_plan_bytes
                ));
            }
            check_chunk_records(body, size)?;
        }
        rest = &rest[9 + body_len..];
        if op == OP_FOOTER {
            return if rest == MAGIC {
                Ok(())
            } else {
                Err("corrupt MCAP (no closing magic after the footer)".into())
            };
        }
    }
    Err("corrupt MCAP (no footer: the file is truncated)".into())
}

/// The records inside one chunk must each fit in the chunk: the mcap crate reserves what an
/// inner record declares before it checks it against the chunk. `body` is the chunk record's
/// body, `size` its declared uncompressed size (already within the limits).
fn check_chunk_records(body: &[u8], size: u64) -> std::result::Result<(), String> {
    let cut = || "corrupt MCAP (a chunk header is cut off)".to_string();
    let u32_at = |at: usize| -> Option<usize> {
        Some(u32::from_le_bytes(body.get(at..at + 4)?.try_into().ok()?) as usize)
    };
    // start time, end time, uncompressed size (8 each), crc (4), compression (string).
    let name_len = u32_at(28).ok_or_else(cut)?;
    let name = body.get(32..32 + name_len).ok_or_else(cut)?;
    let records_at = 32 + name_len + 8;
    let records = body.get(records_at..).ok_or_else(cut)?;
    let size = usize::try_from(size).map_err(|_| cut())?;
    let plain = match name {
        b"" => Cow::Borrowed(records),
        b"zstd" => Cow::Owned(
            zstd::bulk::decompress(records, size)
                .map_err(|e| format!("corrupt MCAP (a zstd chunk does not decompress: {e})"))?,
        ),
        other => {
            return Err(format!(
                "a chunk is compressed with '{}', which this reader does not read",
                String::from_utf8_lossy(other)
            ));
        }
    };
    let mut rest: &[u8] = &plain;
    while !rest.is_empty() {
        let len = rest
            .get(1..9)
            .and_then(|b| b.try_into().ok())
            .map(u64::from_le_bytes)
            .ok_or("corrupt MCAP (a record in a chunk is cut off)")?;
        let fits = usize::try_from(len).ok().filter(|&n| n <= rest.len() - 9);
        let Some(n) = fits else {
            return Err(format!(
                "corrupt MCAP (a record in a chunk declares {len} bytes, the chunk has {} left)",
                rest.len() - 9
            ));
        };
        check_record_fields(rest[0], &rest[9..9 + n])?;
        rest = &rest[9 + n..];
    }
    Ok(())
}

/// A plan read from a file: within `limits` (canvas, strokes, points) and contract 2.
fn checked(plan: Plan, limits: &Limits) -> std::result::Result<Plan, String> {
    let canvas = &plan.meta.canvas;
    limits
        .check_pixels(canvas.height_px as u64, canvas.width_px as u64)
        .map_err(|e| format!("canvas {e}"))?;
    check_count("strokes", plan.strokes.len() as u64, limits.max_strokes)?;
    let points: u64 = plan.strokes.iter().map(|s| s.points.len() as u64).sum();
    check_count("points", points, limits.max_points)?;
    plan.check()?;
    Ok(plan)
}

/// Reads `plan.mcap` or `plan.json` (by extension; MCAP by content otherwise) within the
/// default [`Limits`].
pub fn read_plan(path: &Path) -> Result<Plan> {
    read_plan_within(path, &Limits::default())
}

/// Reads `plan.mcap` or `plan.json` (by extension; MCAP by content otherwise): a file of at
/// most `limits.max_plan_bytes`, a plan within `limits`.
pub fn read_plan_within(path: &Path, limits: &Limits) -> Result<Plan> {
    read_plan_and_bytes_within(path, limits).map(|(plan, _)| plan)
}

/// [`read_plan_within`], and the file's bytes (for what else the file records, e.g. a
/// run.mcap's trace), read once.
pub fn read_plan_and_bytes_within(path: &Path, limits: &Limits) -> Result<(Plan, Vec<u8>)> {
    let bad = |reason: String| CoreError::PlanInvalid {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = read_file_bounded(path, limits.max_plan_bytes).map_err(|e| bad(e.to_string()))?;
    let plan = plan_from_bytes_within(&bytes, path, limits)?;
    Ok((plan, bytes))
}

/// A plan from a file's bytes: MCAP by its magic, else JSON when `path` ends in `.json`.
pub fn plan_from_bytes_within(bytes: &[u8], path: &Path, limits: &Limits) -> Result<Plan> {
    let bad = |reason: String| CoreError::PlanInvalid {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.starts_with(b"\x89MCAP") {
        return plan_from_mcap_bytes_within(bytes, path, limits);
    }
    if path.extension().is_some_and(|e| e == "json") {
        let plan: Plan =
            serde_json::from_slice(bytes).map_err(|e| bad(format!("not a plan JSON ({e})")))?;
        return checked(plan, limits).map_err(bad);
    }
    Err(bad("neither an MCAP file nor a .json plan".into()))
}
