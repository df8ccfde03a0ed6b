//! The message writer run.mcap and cell_log.mcap share ([`Out`]): an `mcap::Writer` with a
//! sequence number per channel, protobuf (Foxglove) and CDR (ROS 2) messages encoded into one
//! reused buffer, and the joint-state pair (Foxglove `JointStates` and its ROS 2 twin) both
//! files write.

use std::collections::BTreeMap;
use std::io::{Seek, Write};

use foxglove::Encode;
use foxglove::messages::{JointState, JointStates};
use ld_kin::{JOINTS, Joints};

use crate::error::Result;
use crate::ros2::{self, Ros2Message};

use super::encode::{ts, werr};

/// An MCAP file being written: its writer, each channel's next sequence number, a buffer.
pub(super) struct Out<W: Write + Seek> {
    w: mcap::Writer<W>,
    seq: BTreeMap<u16, u32>,
    buf: Vec<u8>,
}

impl<W: Write + Seek> std::fmt::Debug for Out<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Out")
            .field("channels", &self.seq.len())
            .finish()
    }
}

impl<W: Write + Seek> Out<W> {
    /// Messages from here on go to `w` (its channels added already).
    pub(super) fn new(w: mcap::Writer<W>) -> Self {
        Self {
            w,
            seq: BTreeMap::new(),
            buf: Vec::with_capacity(4096),
        }
    }

    /// One message of `data` on `channel` at `t_ns` (log and publish time).
    pub(super) fn raw(&mut self, channel: u16, t_ns: u64, data: &[u8]) -> Result<()> {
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

    /// One protobuf message on `channel` at `t_ns`.
    pub(super) fn msg<T: Encode>(&mut self, channel: u16, t_ns: u64, m: &T) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        m.encode(&mut buf).map_err(werr)?;
        let r = self.raw(channel, t_ns, &buf);
        self.buf = buf;
        r
    }

    /// One ROS 2 (CDR) message on `channel` at `t_ns`.
    pub(super) fn ros2_msg<M: Ros2Message>(
        &mut self,
        channel: u16,
        t_ns: u64,
        m: &M,
    ) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        ros2::encode_into(m, &mut buf).map_err(werr)?;
        let r = self.raw(channel, t_ns, &buf);
        self.buf = buf;
        r
    }

    /// The joint states `q` (rad), `v` (rad/s, if known) of the joints `names`: Foxglove on
    /// `channels.0`, ROS 2 on `channels.1`.
    pub(super) fn joint_states(
        &mut self,
        channels: (u16, u16),
        names: &[String],
        t_ns: u64,
        q: &Joints,
        v: Option<&Joints>,
    ) -> Result<()> {
        let fg = JointStates {
            timestamp: Some(ts(t_ns)),
            joints: (0..JOINTS)
                .map(|j| JointState {
                    name: names.get(j).cloned().unwrap_or_default(),
                    position: Some(q[j]),
                    velocity: v.map(|v| v[j]),
                    ..Default::default()
                })
                .collect(),
        };
        let ros = ros2::JointState {
            header: ros2::Header {
                stamp: ros2::Time::from_ns(t_ns),
                frame_id: String::new(),
            },
            name: names.to_vec(),
            position: q.to_vec(),
            velocity: v.map(|v| v.to_vec()).unwrap_or_default(),
            effort: Vec::new(),
        };
        self.msg(channels.0, t_ns, &fg)?;
        self.ros2_msg(channels.1, t_ns, &ros)
    }

    /// Ends the file (summary, index) and gives back the stream it was written to.
    pub(super) fn finish(mut self) -> Result<W> {
        self.w.finish().map_err(werr)?;
        Ok(self.w.into_inner())
    }
}
