//! `run.mcap`: the run for robotics viewers, in Foxglove's well-known schemas (protobuf, from
//! the `foxglove` crate) written with the `mcap` crate (zstd chunks, chunk index, summary):
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/left/joint_states`, `/right/joint_states` | foxglove.JointStates | the six joints (rad, rad/s) |
//! | `/tf` | foxglove.FrameTransforms | `world` → each base, each URDF joint's parent → child link (from our FK), `tool0` → `pen_tip`, `world` → `canvas` |
//! | `/scene` | foxglove.SceneUpdate | at t = 0 the table, canvas, racks and both arms' link cylinders (frame-locked to their links); then each stroke when it is finished |
//! | `/canvas/image` | foxglove.CompressedImage | PNG of the canvas every `snapshot_every` strokes and at the end |
//! | `/plan/meta`, `/plan/stroke` | JSON Schema (ld-core's, contract 2) | the plan; each stroke at its planned start |
//!
//! The prefixed URDFs of both arms are attached (`left_ur5e.urdf`, `right_ur5e.urdf`), and a
//! `run_summary` metadata record holds the summary figures. Every message's log time and
//! publish time are its time in the run (ns from the start). Joint states and transforms are
//! sampled at `rate_hz` (20 Hz by default, lowered for very long runs so that there are at
//! most `max_ticks` samples).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{Cursor, Seek, Write};

use foxglove::Encode;
use foxglove::messages::{
    Color, CompressedImage, CubePrimitive, CylinderPrimitive, FrameTransform, FrameTransforms,
    JointState, JointStates, LinePrimitive, Point3 as FgPoint3, Pose as FgPose, Quaternion,
    SceneEntity, SceneUpdate, Timestamp, Vector3 as FgVector3,
};
use ld_core::Plan;
use ld_core::render::Canvas;
use ld_kin::{Placement, Pose, Side};
use nalgebra::{Translation3, UnitQuaternion};

use crate::body::ArmBody;
use crate::error::{Result, SchedError};
use crate::run::Run;

/// Parameters of the trace.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceParams {
    /// Joint states and transforms per second.
    pub rate_hz: f64,
    /// At most this many samples of joint states and transforms (the rate is lowered).
    pub max_ticks: usize,
    /// A canvas image after every this many finished strokes (and at the end).
    pub snapshot_every: usize,
}

impl Default for TraceParams {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            max_ticks: 50_000,
            snapshot_every: 100,
        }
    }
}

impl TraceParams {
    /// The rate actually used for a run of `makespan_s`.
    pub fn effective_rate_hz(&self, makespan_s: f64) -> f64 {
        if makespan_s > 0.0 && makespan_s * self.rate_hz > self.max_ticks as f64 {
            self.max_ticks as f64 / makespan_s
        } else {
            self.rate_hz
        }
    }
}

fn werr(e: impl std::fmt::Display) -> SchedError {
    SchedError::Write {
        what: "run.mcap".into(),
        reason: e.to_string(),
    }
}

fn ts(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new_checked(sec, (ns % 1_000_000_000) as u32).unwrap_or(Timestamp::MAX)
}

fn ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

fn fg_pose(p: &Pose) -> FgPose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    FgPose {
        position: Some(FgVector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        }),
        orientation: Some(Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }),
    }
}

fn transform(parent: &str, child: &str, p: &Pose, stamp: Timestamp) -> FrameTransform {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    FrameTransform {
        timestamp: Some(stamp),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(FgVector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        }),
        rotation: Some(Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }),
    }
}

fn rgb(c: [u8; 3], a: f64) -> Color {
    Color {
        r: f64::from(c[0]) / 255.0,
        g: f64::from(c[1]) / 255.0,
        b: f64::from(c[2]) / 255.0,
        a,
    }
}

/// Pose of a cylinder primitive whose axis (the primitive's z) runs from `a` to `b`.
fn cylinder_pose(a: &nalgebra::Vector3<f64>, b: &nalgebra::Vector3<f64>) -> Pose {
    let d = b - a;
    let rot = UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &d).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI)
    });
    Pose::from_parts(Translation3::from((a + b) * 0.5), rot)
}

struct Channels {
    joints: [u16; 2],
    tf: u16,
    scene: u16,
    image: u16,
}

struct Out<W: Write + Seek> {
    w: mcap::Writer<W>,
    seq: BTreeMap<u16, u32>,
    buf: Vec<u8>,
}

impl<W: Write + Seek> Out<W> {
    fn channel<T: Encode>(&mut self, topic: &str) -> Result<u16> {
        let schema = T::get_schema().ok_or_else(|| werr("message type without a schema"))?;
        let sid = self
            .w
            .add_schema(&schema.name, &schema.encoding, &schema.data)
            .map_err(werr)?;
        self.w
            .add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())
            .map_err(werr)
    }

    fn raw(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<()> {
        let seq = self.seq.entry(channel).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        *seq += 1;
        self.w.write_to_known_channel(&header, data).map_err(werr)
    }

    fn msg<T: Encode>(&mut self, channel: u16, t_ns: u64, m: &T) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        m.encode(&mut buf).map_err(werr)?;
        let r = self.raw(channel, t_ns, &buf);
        self.buf = buf;
        r
    }
}

/// Things that happen at a time, besides the regular samples.
enum Event {
    StrokeDone(usize),
    Snapshot,
    PlanStroke(usize),
}

/// Encodes the run as MCAP bytes.
pub fn run_mcap_bytes(
    plan: &Plan,
    placement: &Placement,
    run: &Run,
    params: &TraceParams,
) -> Result<Vec<u8>> {
    let mut cur = Cursor::new(Vec::new());
    write_run_mcap(&mut cur, plan, placement, run, params)?;
    Ok(cur.into_inner())
}

/// Writes the run as MCAP to `writer`.
pub fn write_run_mcap<W: Write + Seek>(
    writer: W,
    plan: &Plan,
    placement: &Placement,
    run: &Run,
    params: &TraceParams,
) -> Result<()> {
    let sched = &run.schedule;
    let timeline = &sched.timeline;
    let makespan = timeline.makespan_s();
    // zstd level 1: files about 8 % larger than at the default level, written in about 30 %
    // less time (2000-stroke run: 32.4 vs 30.2 MB, 0.72 vs 1.0 s)
    let opts = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_level(1)
        .profile("layered-depth")
        .chunk_size(Some(4 << 20));
    let mut out = Out {
        w: mcap::Writer::with_options(writer, opts).map_err(werr)?,
        seq: BTreeMap::new(),
        buf: Vec::with_capacity(4096),
    };
    // the URDFs
    for side in Side::BOTH {
        let urdf = placement
            .arm(side)
            .model
            .urdf_string()
            .map_err(|e| SchedError::kin(format!("{side} arm URDF"), e))?;
        out.w
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: format!("{}ur5e.urdf", side.prefix()),
                media_type: "application/xml".into(),
                data: Cow::Owned(urdf.into_bytes()),
            })
            .map_err(werr)?;
    }
    let summary_json = serde_json::to_value(&run.summary).map_err(werr)?;
    let mut meta = BTreeMap::new();
    if let Some(obj) = summary_json.as_object() {
        for (k, v) in obj {
            meta.insert(k.clone(), v.to_string());
        }
    }
    out.w
        .write_metadata(&mcap::records::Metadata {
            name: "run_summary".into(),
            metadata: meta,
        })
        .map_err(werr)?;

    let ch = Channels {
        joints: [
            out.channel::<JointStates>("/left/joint_states")?,
            out.channel::<JointStates>("/right/joint_states")?,
        ],
        tf: out.channel::<FrameTransforms>("/tf")?,
        scene: out.channel::<SceneUpdate>("/scene")?,
        image: out.channel::<CompressedImage>("/canvas/image")?,
    };
    // the plan topics, with ld-core's schemas: copied from its own plan.mcap encoding
    let plan_bytes = ld_core::plan_io::plan_to_mcap_bytes(plan, &|i| {
        ns(sched.stroke_times_s.get(i).map_or(0.0, |t| t.0))
    })
    .map_err(werr)?;
    let mut plan_channels: BTreeMap<String, u16> = BTreeMap::new();
    let mut plan_meta: Option<Vec<u8>> = None;
    let mut plan_strokes: Vec<Vec<u8>> = vec![Vec::new(); plan.strokes.len()];
    for msg in mcap::MessageStream::new(&plan_bytes).map_err(werr)? {
        let msg = msg.map_err(werr)?;
        let topic = msg.channel.topic.clone();
        if !plan_channels.contains_key(&topic) {
            let sid = match &msg.channel.schema {
                Some(s) => out
                    .w
                    .add_schema(&s.name, &s.encoding, &s.data)
                    .map_err(werr)?,
                None => 0,
            };
            let cid = out
                .w
                .add_channel(sid, &topic, &msg.channel.message_encoding, &BTreeMap::new())
                .map_err(werr)?;
            plan_channels.insert(topic.clone(), cid);
        }
        if topic == ld_core::plan_io::META_TOPIC {
            plan_meta = Some(msg.data.into_owned());
        } else if topic == ld_core::plan_io::STROKE_TOPIC {
            let i = msg.sequence as usize;
            if let Some(slot) = plan_strokes.get_mut(i) {
                *slot = msg.data.into_owned();
            }
        }
    }
    let meta_ch = plan_channels.get(ld_core::plan_io::META_TOPIC).copied();
    let stroke_ch = plan_channels.get(ld_core::plan_io::STROKE_TOPIC).copied();

    // events in time order
    let mut events: Vec<(u64, u8, Event)> = Vec::new();
    let mut done: Vec<(f64, usize)> = sched
        .stroke_times_s
        .iter()
        .enumerate()
        .map(|(i, t)| (t.1, i))
        .collect();
    done.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (k, &(t, i)) in done.iter().enumerate() {
        events.push((ns(t), 1, Event::StrokeDone(i)));
        if (k + 1) % params.snapshot_every.max(1) == 0 || k + 1 == done.len() {
            events.push((ns(t), 2, Event::Snapshot));
        }
    }
    for (i, t) in sched.stroke_times_s.iter().enumerate() {
        events.push((ns(t.0), 0, Event::PlanStroke(i)));
    }
    events.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));

    // t = 0: plan meta, static scene
    if let (Some(c), Some(m)) = (meta_ch, &plan_meta) {
        out.raw(c, 0, m)?;
    }
    out.msg(ch.scene, 0, &static_scene(plan, placement, ts(0)))?;

    let canvas_px = [plan.meta.canvas.width_px, plan.meta.canvas.height_px];
    let mut canvas = Canvas::new(canvas_px[0], canvas_px[1]).map_err(werr)?;
    let map = placement
        .px_to_mm([canvas_px[0] as f64, canvas_px[1] as f64])
        .map_err(|e| SchedError::kin("canvas", e))?;
    let mut ev = events.into_iter().peekable();
    let rate = params.effective_rate_hz(makespan);
    let dt = 1.0 / rate;
    let ticks = (makespan / dt).ceil() as usize + 1;
    let mut cursor = [0usize; 2];
    let mut poses: Vec<Pose> = Vec::new();
    let world_from_canvas = *placement.world_from_canvas();
    let tip_from = [
        placement.arm(Side::Left).tool0_from_tip,
        placement.arm(Side::Right).tool0_from_tip,
    ];
    for k in 0..ticks {
        let t = (k as f64 * dt).min(makespan);
        let t_ns = ns(t);
        while let Some((te, _, _)) = ev.peek() {
            if *te > t_ns {
                break;
            }
            let Some((te, _, e)) = ev.next() else { break };
            match e {
                Event::PlanStroke(i) => {
                    if let (Some(c), Some(d)) = (stroke_ch, plan_strokes.get(i)) {
                        out.raw(c, te, d)?;
                    }
                }
                Event::StrokeDone(i) => {
                    let s = &plan.strokes[i];
                    canvas.draw(s);
                    out.msg(ch.scene, te, &stroke_entity(s, &map, ts(te)))?;
                }
                Event::Snapshot => {
                    let png = ld_core::artifacts::png_bytes(&canvas.to_rgb()).map_err(werr)?;
                    let img = CompressedImage {
                        timestamp: Some(ts(te)),
                        frame_id: "canvas".into(),
                        data: png.into(),
                        format: "png".into(),
                    };
                    out.msg(ch.image, te, &img)?;
                }
            }
        }
        let stamp = ts(t_ns);
        let mut tf = FrameTransforms {
            transforms: Vec::with_capacity(24),
        };
        tf.transforms
            .push(transform("world", "canvas", &world_from_canvas, stamp));
        for side in Side::BOTH {
            let i = side.index();
            let arm = timeline.arm(side);
            let segs = &arm.segments;
            while cursor[i] + 1 < segs.len() && segs[cursor[i] + 1].t0_s <= t {
                cursor[i] += 1;
            }
            let (q, v) = match segs.get(cursor[i]) {
                Some(seg) => {
                    let q = seg.q_at(t);
                    let h = 1e-3;
                    let q2 = seg.q_at(t + h);
                    let mut v = [0.0; 6];
                    if seg.moving() && t + h <= seg.t1_s() {
                        for j in 0..6 {
                            v[j] = (q2[j] - q[j]) / h;
                        }
                    }
                    (q, v)
                }
                None => (arm.q0, [0.0; 6]),
            };
            let model = &placement.arm(side).model;
            let names = model.joint_names();
            let js = JointStates {
                timestamp: Some(stamp),
                joints: (0..6)
                    .map(|j| JointState {
                        name: names[j].clone(),
                        position: Some(q[j]),
                        velocity: Some(v[j]),
                        ..Default::default()
                    })
                    .collect(),
            };
            out.msg(ch.joints[i], t_ns, &js)?;
            // transforms: world -> base, then each URDF joint parent -> child
            model.link_poses_into(&q, &mut poses);
            let links = model.links();
            let root = &links[0].name;
            tf.transforms.push(transform(
                "world",
                root,
                &placement.arm(side).world_from_base,
                stamp,
            ));
            for cj in model.chain() {
                let rel = poses[cj.parent_link].inverse() * poses[cj.child_link];
                tf.transforms.push(transform(
                    &links[cj.parent_link].name,
                    &links[cj.child_link].name,
                    &rel,
                    stamp,
                ));
            }
            if let Some(last) = links.last() {
                tf.transforms.push(transform(
                    &last.name,
                    &format!("{}pen_tip", side.prefix()),
                    &tip_from[i],
                    stamp,
                ));
            }
        }
        out.msg(ch.tf, t_ns, &tf)?;
    }
    // anything left (rounding at the very end)
    for (te, _, e) in ev {
        if let Event::PlanStroke(i) = e
            && let (Some(c), Some(d)) = (stroke_ch, plan_strokes.get(i))
        {
            out.raw(c, te, d)?;
        }
    }
    out.w.finish().map_err(werr)?;
    Ok(())
}

/// The finished stroke as a line on the canvas (frame `canvas`, metres, just above the paper).
fn stroke_entity(s: &ld_core::Stroke, map: &ld_kin::PxToMm, stamp: Timestamp) -> SceneUpdate {
    let points = s
        .points
        .iter()
        .map(|p| {
            let mm = map.canvas_mm_from_px([f64::from(p[0]), f64::from(p[1])]);
            FgPoint3 {
                x: mm[0] * 1e-3,
                y: mm[1] * 1e-3,
                z: 0.0005,
            }
        })
        .collect::<Vec<_>>();
    let points = if points.len() == 1 {
        vec![points[0], points[0]]
    } else {
        points
    };
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![SceneEntity {
            timestamp: Some(stamp),
            frame_id: "canvas".into(),
            id: format!("stroke/{}", s.index),
            lines: vec![LinePrimitive {
                r#type: 0,
                pose: Some(fg_pose(&Pose::identity())),
                thickness: f64::from(s.width_px) * map.scale_mm_per_px * 1e-3,
                scale_invariant: false,
                points,
                color: Some(rgb(s.rgb, 1.0)),
                ..Default::default()
            }],
            ..Default::default()
        }],
    }
}

/// Table, canvas, racks with their pens, and both arms' link cylinders (frame-locked).
fn static_scene(plan: &Plan, placement: &Placement, stamp: Timestamp) -> SceneUpdate {
    let c = placement.cell();
    let (w, h) = (c.canvas.width_mm * 1e-3, c.canvas.height_mm * 1e-3);
    let mut entities = Vec::new();
    let table_z = c.canvas.origin_m[2];
    entities.push(SceneEntity {
        timestamp: Some(stamp),
        frame_id: "world".into(),
        id: "table".into(),
        cubes: vec![CubePrimitive {
            pose: Some(fg_pose(&Pose::translation(0.0, -0.1, table_z - 0.011))),
            size: Some(FgVector3 {
                x: 2.2,
                y: 1.4,
                z: 0.02,
            }),
            color: Some(Color {
                r: 0.55,
                g: 0.45,
                b: 0.35,
                a: 1.0,
            }),
        }],
        ..Default::default()
    });
    entities.push(SceneEntity {
        timestamp: Some(stamp),
        frame_id: "canvas".into(),
        id: "canvas".into(),
        cubes: vec![CubePrimitive {
            pose: Some(fg_pose(&Pose::translation(0.5 * w, 0.5 * h, -0.0005))),
            size: Some(FgVector3 {
                x: w,
                y: h,
                z: 0.001,
            }),
            color: Some(Color {
                r: 1.0,
                g: 1.0,
                b: 1.0,
                a: 1.0,
            }),
        }],
        ..Default::default()
    });
    for side in Side::BOTH {
        let rack = &placement.arm(side).config.rack;
        let mut cubes = Vec::new();
        let mut cylinders = Vec::new();
        for slot in 0..rack.slots {
            let Ok(p) = placement.world_from_rack_slot(side, slot) else {
                continue;
            };
            cubes.push(CubePrimitive {
                pose: Some(fg_pose(&(p * Pose::translation(0.0, 0.0, -0.005)))),
                size: Some(FgVector3 {
                    x: rack.pitch_mm * 0.9e-3,
                    y: 0.04,
                    z: 0.01,
                }),
                color: Some(Color {
                    r: 0.3,
                    g: 0.3,
                    b: 0.3,
                    a: 1.0,
                }),
            });
            if let Some(colour) = plan.meta.palette.get(slot) {
                let len = c.pen.length_mm * 1e-3 * 0.5;
                cylinders.push(CylinderPrimitive {
                    pose: Some(fg_pose(&(p * Pose::translation(0.0, 0.0, 0.5 * len)))),
                    size: Some(FgVector3 {
                        x: 2.0 * c.pen.radius_mm * 1e-3,
                        y: 2.0 * c.pen.radius_mm * 1e-3,
                        z: len,
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(rgb(*colour, 1.0)),
                });
            }
        }
        entities.push(SceneEntity {
            timestamp: Some(stamp),
            frame_id: "world".into(),
            id: format!("{}rack", side.prefix()),
            cubes,
            cylinders,
            ..Default::default()
        });
        // the arm: one cylinder per collision shape, in its link's frame, following /tf
        let body = ArmBody::new(placement, side);
        let links = placement.arm(side).model.links();
        for part in &body.parts {
            let Some(link) = links.get(part.link) else {
                continue;
            };
            let pose = cylinder_pose(&part.a_link, &part.b_link);
            let len = (part.b_link - part.a_link).norm();
            let colour = if part.pen {
                Color {
                    r: 0.1,
                    g: 0.1,
                    b: 0.1,
                    a: 1.0,
                }
            } else if part.name.contains("wrist")
                || part.name.contains("shoulder")
                || part.name.contains("elbow")
            {
                Color {
                    r: 0.25,
                    g: 0.55,
                    b: 0.85,
                    a: 0.9,
                }
            } else {
                Color {
                    r: 0.75,
                    g: 0.75,
                    b: 0.78,
                    a: 0.9,
                }
            };
            entities.push(SceneEntity {
                timestamp: Some(stamp),
                frame_id: link.name.clone(),
                id: format!("body/{}", part.name),
                frame_locked: true,
                cylinders: vec![CylinderPrimitive {
                    pose: Some(fg_pose(&pose)),
                    size: Some(FgVector3 {
                        x: 2.0 * part.radius_m,
                        y: 2.0 * part.radius_m,
                        z: len.max(1e-4),
                    }),
                    bottom_scale: 1.0,
                    top_scale: 1.0,
                    color: Some(colour),
                }],
                ..Default::default()
            });
        }
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}
