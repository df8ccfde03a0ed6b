//! The run as two timelines, one per arm: timed motions and waits, back to back from t = 0.

use ld_kin::{Joints, Side, TimedPath};

use crate::zones::Zone;

/// What an arm does on a rack visit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RackStep {
    /// Joint move from wherever the arm is to above the slot.
    ToSlot,
    /// Straight down into the slot (then the gripper opens: pen put back).
    Place,
    /// Straight down onto a docked pen (then the gripper closes: pen picked).
    Pick,
    /// Straight up out of the slot.
    Lift,
}

/// One piece of an arm's timeline.
#[derive(Debug, Clone, PartialEq)]
pub enum Activity {
    /// Standing still.
    Wait,
    /// Pen-change motion at the arm's own rack, slot `color`.
    Rack {
        /// Slot (colour index).
        color: usize,
        /// Which part of the visit.
        step: RackStep,
    },
    /// Pen-up move to above the first point of `stroke`.
    Travel {
        /// The stroke it leads to.
        stroke: usize,
    },
    /// Drawing the stroke (descend, approach, draw, lift).
    Stroke {
        /// Plan index.
        stroke: usize,
    },
    /// Making room for the other arm: a pen-up move away from the middle.
    Retreat,
    /// Back to the home state at the end.
    Home,
}

impl Activity {
    /// The stroke this activity belongs to, if any.
    pub fn stroke(&self) -> Option<usize> {
        match self {
            Self::Travel { stroke } | Self::Stroke { stroke } => Some(*stroke),
            _ => None,
        }
    }
}

/// A timed piece of an arm's timeline.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Start (s from the start of the run).
    pub t0_s: f64,
    /// Duration (s).
    pub duration_s: f64,
    /// What it is.
    pub activity: Activity,
    /// The motion (`None` for a wait).
    pub path: Option<TimedPath>,
    /// Joint state while waiting (and at the start of a motion).
    pub q_start: Joints,
    /// Shared (drawn while the other arm stands still).
    pub shared: bool,
    /// The volumes the arm's body sweeps over the segment, window by window (times from the
    /// segment's start; see [`crate::zones`]).
    pub zones: Vec<Zone>,
}

impl Segment {
    /// End time (s).
    pub fn t1_s(&self) -> f64 {
        self.t0_s + self.duration_s
    }

    /// Joint state at run time `t` (clamped to the segment).
    pub fn q_at(&self, t: f64) -> Joints {
        match &self.path {
            Some(p) => p.q_at(t - self.t0_s),
            None => self.q_start,
        }
    }

    /// `true` if the arm moves.
    pub fn moving(&self) -> bool {
        self.path.is_some()
    }
}

/// The timeline of one arm.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmTimeline {
    /// Which arm.
    pub side: Side,
    /// Segments, back to back from t = 0.
    pub segments: Vec<Segment>,
    /// Joint state at the start.
    pub q0: Joints,
}

impl ArmTimeline {
    /// An empty timeline starting at `q0`.
    pub fn new(side: Side, q0: Joints) -> Self {
        Self {
            side,
            segments: Vec::new(),
            q0,
        }
    }

    /// End time (s).
    pub fn end_s(&self) -> f64 {
        self.segments.last().map_or(0.0, Segment::t1_s)
    }

    /// Joint state at the end.
    pub fn q_end(&self) -> Joints {
        self.segments.last().map_or(self.q0, |s| s.q_at(s.t1_s()))
    }

    /// Index of the segment active at `t` (the last one at or after the end).
    pub fn segment_at(&self, t: f64) -> Option<usize> {
        if self.segments.is_empty() {
            return None;
        }
        let i = self.segments.partition_point(|s| s.t0_s <= t);
        Some(i.saturating_sub(1))
    }

    /// Joint state at run time `t`.
    pub fn q_at(&self, t: f64) -> Joints {
        match self.segment_at(t) {
            Some(i) => self.segments[i].q_at(t),
            None => self.q0,
        }
    }
}

/// Both arms' timelines.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// Left, right.
    pub arms: [ArmTimeline; 2],
}

impl Timeline {
    /// Makespan: when the later arm is done (s).
    pub fn makespan_s(&self) -> f64 {
        self.arms[0].end_s().max(self.arms[1].end_s())
    }

    /// One arm's timeline.
    pub fn arm(&self, side: Side) -> &ArmTimeline {
        &self.arms[side.index()]
    }
}
