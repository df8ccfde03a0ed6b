//! Writes run.mcap: the channels, then the messages in time order, one method of
//! [`RunWriter`] per topic family; [`write_run_mcap`] and [`run_mcap_bytes`] are the entry
//! points.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::io::{self, Seek, Write};

use foxglove::messages::{
    CompressedImage, FrameTransform, FrameTransforms, JointStates, PointCloud, SceneUpdate,
    Timestamp,
};
use ld_core::Plan;
use ld_core::plan_io::{META_TOPIC, STROKE_TOPIC};
use ld_core::render::Canvas;
use ld_kin::{JOINTS, Joints, PerArm, Placement, Pose, PxToMm, Side};

use crate::error::{Result, SchedError};
use crate::ros2;
use crate::run::Run;
use crate::scheduler::Schedule;
use crate::timeline::Cursor;

use super::encode::{
    add_channel, add_plan_channel, add_ros2_channel, fg_pose, joint_topic, ns, plan_schemas,
    robot_description_topic, ros2_joint_topic, transform, ts, werr,
};
use super::events::{Event, Happening, events};
use super::levels::{CLOUD_STRIDE, StrokeLevels, cloud_fields, packed_points};
use super::out::Out;
use super::params::{JointSeries, TraceParams};
use super::scene::{static_scene, stroke_entity};
use super::stroke_arms::{add_stroke_arm_channel, stroke_arm};

/// The channels of run.mcap.
#[derive(Debug, Clone)]
struct Channels {
    robot_description: PerArm<u16>,
    joints: PerArm<u16>,
    joints_ros2: PerArm<u16>,
    tf: u16,
    scene: u16,
    strokes: Vec<u16>,
    image: u16,
    plan_meta: u16,
    plan_stroke: u16,
    /// `/run/stroke_arm`: which arm drew each stroke.
    stroke_arm: u16,
    /// Per [`TraceParams::joint_series`]: (foxglove, ROS 2) channel.
    series: Vec<(u16, u16)>,
}

/// Writes run.mcap, one method per topic family, in the order the file holds them.
struct RunWriter<'a, W: Write + Seek> {
    out: Out<W>,
    plan: &'a Plan,
    placement: &'a Placement,
    schedule: &'a Schedule,
    ch: Channels,
    /// The canvas as drawn so far (for the images).
    canvas: Canvas,
    map: PxToMm,
    /// Scratch for link poses.
    poses: Vec<Pose>,
    /// The finished strokes in the order they were finished, each as its packed cloud points.
    done_points: Vec<Vec<u8>>,
}

impl<'a, W: Write + Seek> RunWriter<'a, W> {
    /// Starts the file: both arms' URDFs attached, the summary as metadata, every channel.
    fn new(
        writer: W,
        plan: &'a Plan,
        placement: &'a Placement,
        run: &'a Run,
        series: &[JointSeries],
    ) -> Result<Self> {
        // zstd level 1: files about 8 % larger than at the default level, written in about
        // 30 % less time (2000-stroke run: 32.4 vs 30.2 MB, 0.72 vs 1.0 s)
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .profile("layered-depth")
            .chunk_size(Some(4 << 20));
        let mut w = mcap::Writer::with_options(writer, opts).map_err(werr)?;
        attach_urdfs(&mut w, placement)?;
        write_summary_metadata(&mut w, run)?;
        let plan_schemas = plan_schemas(plan)?;
        let mut per_arm = |f: &dyn Fn(Side) -> String, ros: bool| -> Result<PerArm<u16>> {
            let mut ids = [0u16; 2];
            for (k, side) in Side::BOTH.into_iter().enumerate() {
                ids[k] = if ros {
                    add_ros2_channel::<ros2::JointState, _>(&mut w, &f(side))?
                } else {
                    add_channel::<JointStates, _>(&mut w, &f(side))?
                };
            }
            Ok(PerArm::new(ids[0], ids[1]))
        };
        let joints = per_arm(&|side| joint_topic(side), false)?;
        let joints_ros2 = per_arm(&|side| ros2_joint_topic(&joint_topic(side)), true)?;
        let mut robot_description = [0u16; 2];
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            robot_description[k] =
                add_ros2_channel::<ros2::RosString, _>(&mut w, &robot_description_topic(side))?;
        }
        let levels = StrokeLevels::for_strokes(plan.strokes.len()).levels;
        let ch = Channels {
            robot_description: PerArm::new(robot_description[0], robot_description[1]),
            joints,
            joints_ros2,
            tf: add_channel::<FrameTransforms, _>(&mut w, "/tf")?,
            scene: add_channel::<SceneUpdate, _>(&mut w, "/scene")?,
            strokes: (0..levels)
                .map(|l| add_channel::<PointCloud, _>(&mut w, &StrokeLevels::topic(l)))
                .collect::<Result<_>>()?,
            image: add_channel::<CompressedImage, _>(&mut w, "/canvas/image")?,
            plan_meta: add_plan_channel(&mut w, &plan_schemas, META_TOPIC)?,
            plan_stroke: add_plan_channel(&mut w, &plan_schemas, STROKE_TOPIC)?,
            stroke_arm: add_stroke_arm_channel(&mut w)?,
            series: series
                .iter()
                .map(|s| {
                    Ok((
                        add_channel::<JointStates, _>(&mut w, &s.topic)?,
                        add_ros2_channel::<ros2::JointState, _>(
                            &mut w,
                            &ros2_joint_topic(&s.topic),
                        )?,
                    ))
                })
                .collect::<Result<_>>()?,
        };
        let canvas_px = [plan.meta.canvas.width_px, plan.meta.canvas.height_px];
        Ok(Self {
            out: Out::new(w),
            plan,
            placement,
            schedule: &run.schedule,
            ch,
            canvas: Canvas::new(canvas_px[0], canvas_px[1]).map_err(werr)?,
            map: placement
                .px_to_mm([canvas_px[0] as f64, canvas_px[1] as f64])
                .map_err(|e| SchedError::kin("canvas", e))?,
            poses: Vec::new(),
            done_points: Vec::with_capacity(plan.strokes.len()),
        })
    }

    /// `/<side>/robot_description`: each arm's URDF, at t = 0.
    fn robot_descriptions(&mut self) -> Result<()> {
        for side in Side::BOTH {
            let data = arm_urdf(self.placement, side)?;
            self.out.ros2_msg(
                self.ch.robot_description[side],
                0,
                &ros2::RosString { data },
            )?;
        }
        Ok(())
    }

    /// `/plan/meta`: the plan's meta message, at t = 0.
    fn plan_meta(&mut self) -> Result<()> {
        let data = serde_json::to_vec(&self.plan.meta).map_err(werr)?;
        self.out.raw(self.ch.plan_meta, 0, &data)
    }

    /// `/plan/stroke` and `/run/stroke_arm`: stroke `i` and the arm that draws it, at its
    /// planned start.
    fn plan_stroke(&mut self, i: usize, t_ns: u64) -> Result<()> {
        let Some(s) = self.plan.strokes.get(i) else {
            return Ok(());
        };
        let data = serde_json::to_vec(s).map_err(werr)?;
        self.out.raw(self.ch.plan_stroke, t_ns, &data)?;
        if let Some(m) = stroke_arm(self.schedule, i) {
            let data = serde_json::to_vec(&m).map_err(werr)?;
            self.out.raw(self.ch.stroke_arm, t_ns, &data)?;
        }
        Ok(())
    }

    /// `/scene` at t = 0: table, canvas, racks and both arms' bodies.
    fn static_scene(&mut self) -> Result<()> {
        let update = static_scene(self.plan, self.placement, ts(0));
        self.out.msg(self.ch.scene, 0, &update)
    }

    /// `/scene`: stroke `i` finished (and drawn on the canvas of the images).
    fn stroke_done(&mut self, i: usize, t_ns: u64) -> Result<()> {
        let Some(s) = self.plan.strokes.get(i) else {
            return Ok(());
        };
        self.canvas.draw(s);
        let update = stroke_entity(s, &self.map, ts(t_ns));
        self.out.msg(self.ch.scene, t_ns, &update)?;
        self.done_points.push(packed_points(s, &self.map));
        self.stroke_clouds(t_ns)
    }

    /// `/canvas/strokes/<level>`: the levels that change now that one more stroke is finished.
    fn stroke_clouds(&mut self, t_ns: u64) -> Result<()> {
        for (level, range) in StrokeLevels::updates(self.done_points.len()) {
            let Some(&channel) = self.ch.strokes.get(level) else {
                continue;
            };
            let data: Vec<u8> = self.done_points[range].concat();
            let cloud = PointCloud {
                timestamp: Some(ts(t_ns)),
                frame_id: "canvas".into(),
                pose: Some(fg_pose(&Pose::identity())),
                point_stride: CLOUD_STRIDE as u32,
                fields: cloud_fields(),
                data: data.into(),
            };
            self.out.msg(channel, t_ns, &cloud)?;
        }
        Ok(())
    }

    /// `/canvas/image`: the canvas as drawn so far.
    fn canvas_image(&mut self, t_ns: u64) -> Result<()> {
        let png = ld_core::artifacts::png_bytes(&self.canvas.to_rgb()).map_err(werr)?;
        let img = CompressedImage {
            timestamp: Some(ts(t_ns)),
            frame_id: "canvas".into(),
            data: png.into(),
            format: "png".into(),
        };
        self.out.msg(self.ch.image, t_ns, &img)
    }

    fn event(&mut self, e: Event) -> Result<()> {
        match e.what {
            Happening::PlanStroke(i) => self.plan_stroke(i, e.t_ns),
            Happening::StrokeDone(i) => self.stroke_done(i, e.t_ns),
            Happening::Snapshot => self.canvas_image(e.t_ns),
        }
    }

    /// `/left/joint_states`, `/right/joint_states` and `/tf` at run time `t`.
    fn arm_states(&mut self, t: f64, cursors: &mut PerArm<Cursor<'_>>) -> Result<()> {
        let t_ns = ns(t);
        let stamp = ts(t_ns);
        let mut tf = FrameTransforms {
            transforms: Vec::with_capacity(24),
        };
        tf.transforms.push(transform(
            "world",
            "canvas",
            self.placement.world_from_canvas(),
            stamp,
        ));
        for side in Side::BOTH {
            let (q, v) = joint_state(&mut cursors[side], t);
            let channels = (self.ch.joints[side], self.ch.joints_ros2[side]);
            self.joint_states(channels, side, t_ns, &q, Some(&v))?;
            self.arm_transforms(side, &q, stamp, &mut tf.transforms);
        }
        self.out.msg(self.ch.tf, t_ns, &tf)
    }

    /// The joint states of `side` at `q` (rad), `v` (rad/s, if known): foxglove on
    /// `channels.0`, ROS 2 on `channels.1`.
    fn joint_states(
        &mut self,
        channels: (u16, u16),
        side: Side,
        t_ns: u64,
        q: &Joints,
        v: Option<&Joints>,
    ) -> Result<()> {
        let names = self.placement.arm(side).model.joint_names();
        self.out.joint_states(channels, names, t_ns, q, v)
    }

    /// The samples of extra joint series `k` from `next[k]` up to run time `until_ns`
    /// (inclusive); `next[k]` moves past them.
    fn series_until(
        &mut self,
        series: &[JointSeries],
        next: &mut [usize],
        until_ns: u64,
    ) -> Result<()> {
        for (k, s) in series.iter().enumerate() {
            let Some(&channels) = self.ch.series.get(k) else {
                continue;
            };
            while let Some((t, q)) = s.samples.get(next[k]).filter(|(t, _)| ns(*t) <= until_ns) {
                self.joint_states(channels, s.side, ns(*t), q, None)?;
                next[k] += 1;
            }
        }
        Ok(())
    }

    /// `world` → base, each URDF joint's parent → child link at `q`, `tool0` → pen tip.
    fn arm_transforms(
        &mut self,
        side: Side,
        q: &Joints,
        stamp: Timestamp,
        out: &mut Vec<FrameTransform>,
    ) {
        let arm = self.placement.arm(side);
        let model = &arm.model;
        model.link_poses_into(q, &mut self.poses);
        let links = model.links();
        out.push(transform(
            "world",
            &links[0].name,
            &arm.world_from_base,
            stamp,
        ));
        for cj in model.chain() {
            let rel = self.poses[cj.parent_link].inverse() * self.poses[cj.child_link];
            out.push(transform(
                &links[cj.parent_link].name,
                &links[cj.child_link].name,
                &rel,
                stamp,
            ));
        }
        if let Some(last) = links.last() {
            out.push(transform(
                &last.name,
                &format!("{}pen_tip", side.prefix()),
                &arm.tool0_from_tip,
                stamp,
            ));
        }
    }

    fn finish(self) -> Result<()> {
        self.out.finish().map(|_| ())
    }
}

/// An arm's joint state (rad) and velocity (rad/s: a 1 ms forward difference inside a
/// motion, 0 standing still) at run time `t`.
fn joint_state(cursor: &mut Cursor<'_>, t: f64) -> (Joints, Joints) {
    let Some(seg) = cursor.segment(t) else {
        return (cursor.q(t), [0.0; JOINTS]);
    };
    let q = seg.q_at(t);
    let h = 1e-3;
    let q2 = seg.q_at(t + h);
    let mut v = [0.0; JOINTS];
    if seg.moving() && t + h <= seg.t1_s() {
        for j in 0..JOINTS {
            v[j] = (q2[j] - q[j]) / h;
        }
    }
    (q, v)
}

/// The arm's prefixed URDF as XML, the robot named with the prefix too (`left_ur5e`), so that
/// a viewer keeping one model per robot name keeps both arms.
pub(super) fn arm_urdf(placement: &Placement, side: Side) -> Result<String> {
    let mut robot = placement.arm(side).model.urdf().clone();
    if !robot.name.starts_with(side.prefix()) {
        robot.name = format!("{}{}", side.prefix(), robot.name);
    }
    urdf_rs::write_to_string(&robot).map_err(|e| SchedError::Write {
        what: format!("the {side} arm's URDF"),
        reason: e.to_string(),
    })
}

pub(super) fn attach_urdfs<W: Write + Seek>(
    w: &mut mcap::Writer<W>,
    placement: &Placement,
) -> Result<()> {
    for side in Side::BOTH {
        let urdf = arm_urdf(placement, side)?;
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: format!("{}ur5e.urdf", side.prefix()),
            media_type: "application/xml".into(),
            data: Cow::Owned(urdf.into_bytes()),
        })
        .map_err(werr)?;
    }
    Ok(())
}

/// The summary figures as the `run_summary` metadata record (values as JSON text).
fn write_summary_metadata<W: Write + Seek>(w: &mut mcap::Writer<W>, run: &Run) -> Result<()> {
    let summary_json = serde_json::to_value(&run.summary).map_err(werr)?;
    let mut meta = BTreeMap::new();
    if let Some(obj) = summary_json.as_object() {
        for (k, v) in obj {
            meta.insert(k.clone(), v.to_string());
        }
    }
    w.write_metadata(&mcap::records::Metadata {
        name: "run_summary".into(),
        metadata: meta,
    })
    .map_err(werr)
}

/// Encodes the run as MCAP bytes.
pub fn run_mcap_bytes(
    plan: &Plan,
    placement: &Placement,
    run: &Run,
    params: &TraceParams,
) -> Result<Vec<u8>> {
    let mut cur = io::Cursor::new(Vec::new());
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
    let timeline = &run.schedule.timeline;
    for s in &params.joint_series {
        s.check()?;
    }
    let series = params.joint_series.as_slice();
    let mut series_next = vec![0usize; series.len()];
    let mut out = RunWriter::new(writer, plan, placement, run, series)?;
    out.robot_descriptions()?;
    out.plan_meta()?;
    out.static_scene()?;
    let mut events = events(&run.schedule.stroke_times_s, params.snapshot_every).into_iter();
    let mut next = events.next();
    let rate = params.effective_rate_hz(timeline.makespan_s());
    let mut cursors = PerArm::from_fn(|side| timeline.arm(side).cursor());
    for t in timeline.sample_times(1.0 / rate).iter() {
        let t_ns = ns(t);
        while let Some(e) = next.filter(|e| e.t_ns <= t_ns) {
            out.event(e)?;
            next = events.next();
        }
        out.series_until(series, &mut series_next, t_ns)?;
        out.arm_states(t, &mut cursors)?;
    }
    // extra joint samples past the end of the run
    out.series_until(series, &mut series_next, u64::MAX)?;
    // plan messages left (rounding at the very end)
    for e in next.into_iter().chain(events) {
        if let Happening::PlanStroke(i) = e.what {
            out.plan_stroke(i, e.t_ns)?;
        }
    }
    out.finish()
}
