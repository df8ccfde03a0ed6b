//! The statements of a motion before they are written ([`Stmt`]); the move before a sync
//! point stops there ([`stop_at_syncs`]).

use ld_kin::{Joints, Phase, Pose};

use crate::handshake::SyncPoint;

/// One statement of a motion, before it is written.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Stmt {
    /// `movel` to the pen tip's `pose` (the arm then at `q`) at tip speed `v` (m/s), blend
    /// radius `r` (m).
    Linear {
        pose: Pose,
        q: Joints,
        phase: Phase,
        v: f64,
        r: f64,
    },
    /// `movej` to `q` (the pen tip then at `pose`) at joint speed `v` (rad/s), blend
    /// radius `r` (m).
    Joint {
        q: Joints,
        pose: Pose,
        v: f64,
        r: f64,
    },
    /// `ld_sync(window, need)`.
    Sync(SyncPoint),
}

impl Stmt {
    /// The blend radius of a move (`None` for a sync point).
    pub(super) fn blend_mut(&mut self) -> Option<&mut f64> {
        match self {
            Self::Linear { r, .. } | Self::Joint { r, .. } => Some(r),
            Self::Sync(_) => None,
        }
    }
}

/// Every move right before a sync point stops at its target (`r=0`): the controller runs
/// the statement after a blended move when the robot enters the blend radius.
pub(super) fn stop_at_syncs(stmts: &mut [Stmt]) {
    for k in 1..stmts.len() {
        if matches!(stmts[k], Stmt::Sync(_))
            && let Some(r) = stmts[k - 1].blend_mut()
        {
            *r = 0.0;
        }
    }
}
