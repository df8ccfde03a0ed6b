//! `cell_log.mcap`: the flight recorder of a run on the cell ([`CellLog`]) — what the arms
//! really did, in the encodings run.mcap gives what they were planned to do, so that a viewer
//! shows both together:
//!
//! - `/<side>/actual/joint_states` (Foxglove `JointStates`) and its ROS 2 twin
//!   `/<side>/actual/joint_states/ros2` (`sensor_msgs/msg/JointState`): the controller's
//!   actual joints (rad) and speeds (rad/s, when known), joint names as in run.mcap;
//! - `/<side>/actual/tcp` (Foxglove `PoseInFrame`, frame `world`): the TCP pose the controller
//!   reports in its base frame (`[x, y, z, rx, ry, rz]`, m and rotation vector), placed in the
//!   world by the cell;
//! - `/cell/state` (JSON, schema [`STATE_SCHEMA`]): an arm's robot mode, safety status and
//!   program state, written when they change;
//! - `/cell/events` (Foxglove `Log`): steps, window releases, faults (a text starting with
//!   `FAULT` is logged at level error, the rest at info);
//! - `/<side>/robot_description` (`std_msgs/msg/String`, at t = 0) and the URDFs attached, as
//!   in run.mcap, so that the viewers draw the arms.
//!
//! Times are seconds from the start of the run (the executor's clock); messages may come in
//! any order.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use foxglove::messages::{JointStates, Log, PoseInFrame};
use ld_kin::{Joints, PerArm, Placement, Pose, Side};
use nalgebra::{Translation3, UnitQuaternion, Vector3};

use crate::error::{Result, SchedError};
use crate::ros2;

use super::encode::{
    add_channel, add_ros2_channel, fg_pose, joint_topic, ns, robot_description_topic,
    ros2_joint_topic, ts,
};
use super::out::Out;
use super::writer::{arm_urdf, attach_urdfs};

/// The file's name in a run folder.
pub const CELL_LOG_FILE: &str = "cell_log.mcap";

/// The topic of `/cell/state`.
pub const STATE_TOPIC: &str = "/cell/state";

/// The topic of `/cell/events`.
pub const EVENTS_TOPIC: &str = "/cell/events";

/// The JSON Schema of a `/cell/state` message.
pub const STATE_SCHEMA: &str = r#"{"title":"ld.CellState","type":"object","properties":{"arm":{"type":"string"},"t_s":{"type":"number"},"robot_mode":{"type":"string"},"safety_status":{"type":"string"},"program_state":{"type":"string"}},"required":["arm","t_s","robot_mode","safety_status","program_state"]}"#;

/// The actual joint states topic of `side`: `/<side>/actual/joint_states`.
pub fn actual_joint_topic(side: Side) -> String {
    joint_topic(side).replacen("/joint_states", "/actual/joint_states", 1)
}

/// The actual TCP topic of `side`: `/<side>/actual/tcp`.
pub fn actual_tcp_topic(side: Side) -> String {
    format!("/{}/actual/tcp", side.name())
}

fn log_err(e: SchedError) -> SchedError {
    match e {
        SchedError::Write { reason, .. } => SchedError::Write {
            what: CELL_LOG_FILE.into(),
            reason,
        },
        e => e,
    }
}

/// The channels of cell_log.mcap.
#[derive(Debug, Clone)]
struct Channels {
    joints: PerArm<(u16, u16)>,
    tcp: PerArm<u16>,
    state: u16,
    events: u16,
}

/// The flight recorder: writes cell_log.mcap to `W` ([`CellLog::finish`] ends the file).
pub struct CellLog<W: Write + Seek> {
    out: Out<W>,
    ch: Channels,
    names: PerArm<Vec<String>>,
    /// The controller's base frame (DH frame 0) in the world, per arm.
    world_from_dh0: PerArm<Pose>,
}

impl<W: Write + Seek> std::fmt::Debug for CellLog<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CellLog").field("ch", &self.ch).finish()
    }
}

impl<W: Write + Seek> CellLog<W> {
    /// Starts the file for the arms of `placement`: the URDFs attached, every channel, the
    /// robot descriptions at t = 0.
    pub fn new(writer: W, placement: &Placement) -> Result<Self> {
        Self::start(writer, placement).map_err(log_err)
    }

    fn start(writer: W, placement: &Placement) -> Result<Self> {
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(1)
            .profile("layered-depth")
            // a chunk holds about 10 s of a run at 100 Hz: what a crash can lose
            .chunk_size(Some(1 << 20));
        let werr = |e: mcap::McapError| SchedError::Write {
            what: CELL_LOG_FILE.into(),
            reason: e.to_string(),
        };
        let mut w = mcap::Writer::with_options(writer, opts).map_err(werr)?;
        attach_urdfs(&mut w, placement)?;
        let mut joints = Vec::new();
        let mut tcp = Vec::new();
        let mut descriptions = Vec::new();
        for side in Side::BOTH {
            let topic = actual_joint_topic(side);
            joints.push((
                add_channel::<JointStates, _>(&mut w, &topic)?,
                add_ros2_channel::<ros2::JointState, _>(&mut w, &ros2_joint_topic(&topic))?,
            ));
            tcp.push(add_channel::<PoseInFrame, _>(
                &mut w,
                &actual_tcp_topic(side),
            )?);
            descriptions.push(add_ros2_channel::<ros2::RosString, _>(
                &mut w,
                &robot_description_topic(side),
            )?);
        }
        let sid = w
            .add_schema("ld.CellState", "jsonschema", STATE_SCHEMA.as_bytes())
            .map_err(werr)?;
        let state = w
            .add_channel(sid, STATE_TOPIC, "json", &BTreeMap::new())
            .map_err(werr)?;
        let events = add_channel::<Log, _>(&mut w, EVENTS_TOPIC)?;
        let ch = Channels {
            joints: PerArm::new(joints[0], joints[1]),
            tcp: PerArm::new(tcp[0], tcp[1]),
            state,
            events,
        };
        let mut out = Out::new(w);
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let data = arm_urdf(placement, side)?;
            out.ros2_msg(descriptions[k], 0, &ros2::RosString { data })?;
        }
        Ok(Self {
            out,
            ch,
            names: PerArm::from_fn(|side| placement.arm(side).model.joint_names().to_vec()),
            world_from_dh0: PerArm::from_fn(|side| {
                let arm = placement.arm(side);
                arm.world_from_base * arm.model.geometry().root_from_dh0
            }),
        })
    }

    /// `side`'s actual joints `q` (rad) and speeds `qd` (rad/s, if known) at `t_s`.
    pub fn joint_state(
        &mut self,
        side: Side,
        t_s: f64,
        q: &Joints,
        qd: Option<&Joints>,
    ) -> Result<()> {
        self.out
            .joint_states(self.ch.joints[side], &self.names[side], ns(t_s), q, qd)
            .map_err(log_err)
    }

    /// `side`'s actual TCP pose at `t_s`, as the controller reports it in its base frame:
    /// `[x, y, z, rx, ry, rz]` (m, rotation vector in rad).
    pub fn tcp(&mut self, side: Side, t_s: f64, pose: &[f64; 6]) -> Result<()> {
        let dh0_from_tcp = Pose::from_parts(
            Translation3::new(pose[0], pose[1], pose[2]),
            UnitQuaternion::from_scaled_axis(Vector3::new(pose[3], pose[4], pose[5])),
        );
        let t_ns = ns(t_s);
        let m = PoseInFrame {
            timestamp: Some(ts(t_ns)),
            frame_id: "world".into(),
            pose: Some(fg_pose(&(self.world_from_dh0[side] * dh0_from_tcp))),
        };
        self.out.msg(self.ch.tcp[side], t_ns, &m).map_err(log_err)
    }

    /// `side`'s robot mode, safety status and program state at `t_s`.
    pub fn state(
        &mut self,
        side: Side,
        t_s: f64,
        robot_mode: &str,
        safety_status: &str,
        program_state: &str,
    ) -> Result<()> {
        let data = serde_json::to_vec(&serde_json::json!({
            "arm": side.name(),
            "t_s": t_s,
            "robot_mode": robot_mode,
            "safety_status": safety_status,
            "program_state": program_state,
        }))
        .map_err(|e| SchedError::Write {
            what: CELL_LOG_FILE.into(),
            reason: e.to_string(),
        })?;
        self.out.raw(self.ch.state, ns(t_s), &data).map_err(log_err)
    }

    /// An event at `t_s` (a step, a window released, a fault: `FAULT…` is logged as an
    /// error).
    pub fn event(&mut self, t_s: f64, text: &str) -> Result<()> {
        let level = if text.starts_with("FAULT") {
            foxglove::messages::log::Level::Error
        } else {
            foxglove::messages::log::Level::Info
        };
        let t_ns = ns(t_s);
        let m = Log {
            timestamp: Some(ts(t_ns)),
            level: level as i32,
            message: text.to_owned(),
            name: "ldcore.cell".into(),
            file: String::new(),
            line: 0,
        };
        self.out.msg(self.ch.events, t_ns, &m).map_err(log_err)
    }

    /// Ends the file (its summary and index) and gives back the stream it was written to.
    pub fn finish(self) -> Result<W> {
        self.out.finish().map_err(log_err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::placement;

    #[test]
    fn the_flight_recorder_holds_what_it_was_given() {
        let pl = placement();
        let mut cur = std::io::Cursor::new(Vec::new());
        let mut log = CellLog::new(&mut cur, pl).unwrap_or_else(|e| panic!("{e}"));
        let q = [0.1, -1.2, 1.3, -1.4, -1.5, 0.6];
        for k in 0..5 {
            let t = f64::from(k) * 0.01;
            let r = log
                .joint_state(Side::Left, t, &q, Some(&[0.0; 6]))
                .and_then(|()| log.joint_state(Side::Right, t, &q, None))
                .and_then(|()| log.tcp(Side::Left, t, &[0.4, 0.1, 0.2, 0.0, 3.1, 0.0]));
            r.unwrap_or_else(|e| panic!("{e}"));
        }
        log.state(Side::Right, 0.02, "RUNNING", "NORMAL", "PLAYING")
            .and_then(|()| log.event(0.03, "FAULT: right arm protective stop"))
            .and_then(|()| log.finish().map(|_| ()))
            .unwrap_or_else(|e| panic!("{e}"));
        let bytes = cur.into_inner();
        let summary = mcap::Summary::read(&bytes)
            .unwrap_or_else(|e| panic!("{e}"))
            .unwrap_or_else(|| panic!("no summary"));
        let count = |topic: &str| -> u64 {
            let stats = summary
                .stats
                .as_ref()
                .map(|s| s.channel_message_counts.clone());
            summary
                .channels
                .values()
                .find(|c| c.topic == topic)
                .and_then(|c| stats.and_then(|s| s.get(&c.id).copied()))
                .unwrap_or(0)
        };
        assert_eq!(count("/left/actual/joint_states"), 5);
        assert_eq!(count("/left/actual/joint_states/ros2"), 5);
        assert_eq!(count("/right/actual/joint_states"), 5);
        assert_eq!(count("/left/actual/tcp"), 5);
        assert_eq!(count("/right/actual/tcp"), 0);
        assert_eq!(count(STATE_TOPIC), 1);
        assert_eq!(count(EVENTS_TOPIC), 1);
        assert_eq!(count("/left/robot_description"), 1);
        assert_eq!(summary.attachment_indexes.len(), 2);
        // the joint states in run.mcap's encodings, names and all
        let mut seen = 0;
        for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{e}")) {
            let m = m.unwrap_or_else(|e| panic!("{e}"));
            match m.channel.topic.as_str() {
                "/right/actual/joint_states" => {
                    use foxglove::Decode;
                    let js = JointStates::decode(&m.data[..]).unwrap_or_else(|e| panic!("{e}"));
                    let names = pl.arm(Side::Right).model.joint_names();
                    assert_eq!(js.joints.len(), 6);
                    assert_eq!(js.joints[2].name, names[2]);
                    assert_eq!(js.joints[2].position, Some(1.3));
                    assert_eq!(js.joints[2].velocity, None);
                    seen += 1;
                }
                STATE_TOPIC => {
                    let v: serde_json::Value =
                        serde_json::from_slice(&m.data).unwrap_or_else(|e| panic!("{e}"));
                    assert_eq!(v["arm"], "right");
                    assert_eq!(v["safety_status"], "NORMAL");
                    assert_eq!(m.log_time, 20_000_000);
                }
                EVENTS_TOPIC => {
                    use foxglove::Decode;
                    let log = Log::decode(&m.data[..]).unwrap_or_else(|e| panic!("{e}"));
                    assert_eq!(log.level, foxglove::messages::log::Level::Error as i32);
                    assert!(log.message.contains("protective stop"));
                }
                "/left/actual/tcp" => {
                    use foxglove::Decode;
                    let p = PoseInFrame::decode(&m.data[..]).unwrap_or_else(|e| panic!("{e}"));
                    // the pose in the world: the arm's base frame placed by the cell
                    let arm = pl.arm(Side::Left);
                    let want = arm.world_from_base
                        * arm.model.geometry().root_from_dh0
                        * Translation3::new(0.4, 0.1, 0.2);
                    let got = p.pose.and_then(|p| p.position).unwrap_or_default();
                    let w = want.translation.vector;
                    assert!((got.x - w.x).abs() + (got.y - w.y).abs() + (got.z - w.z).abs() < 1e-9);
                }
                _ => {}
            }
        }
        assert_eq!(seen, 5);
    }
}
