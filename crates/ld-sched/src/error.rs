//! The one error type of ld-sched.

use ld_kin::KinError;

/// Everything that can go wrong between a plan and a verified two-arm run.
#[derive(Debug, thiserror::Error)]
pub enum SchedError {
    /// Kinematics failed (a stroke out of reach, a pen-change move into a singularity, …).
    #[error("{context}: {source}")]
    Kin {
        /// What was being planned (e.g. `left arm, stroke 12`).
        context: String,
        /// The kinematics error.
        #[source]
        source: KinError,
    },
    /// The plan has no strokes or its canvas size is unusable.
    #[error("plan: {reason}")]
    Plan {
        /// What is wrong.
        reason: String,
    },
    /// A stroke's pen has no slot in the rack of the arm that must draw it.
    #[error(
        "pen {color} has no slot in the {arm} arm's rack ({slots} slots, arms.{arm}.rack.slots); {strokes} strokes of that arm use it (first: stroke {first_stroke})"
    )]
    NoRackSlot {
        /// `left` or `right`.
        arm: String,
        /// The pen, an index into `Plan::pens` (its palette index in a plan of one width):
        /// its rack slot.
        color: usize,
        /// Slots of that rack.
        slots: usize,
        /// How many strokes of that arm use the pen.
        strokes: usize,
        /// The first of them.
        first_stroke: usize,
    },
    /// A rack slot lies in (or within the clearance of) the other arm's half.
    #[error(
        "the {arm} arm's rack slot {slot} lies in the other arm's half: {by_mm:.1} mm past the canvas middle line (x = {mid_mm:.1} mm in the canvas frame)"
    )]
    RackInOtherHalf {
        /// `left` or `right`.
        arm: String,
        /// Slot index.
        slot: usize,
        /// How far past the middle line (mm).
        by_mm: f64,
        /// The middle line, canvas x (mm).
        mid_mm: f64,
    },
    /// A pen-change move would enter the other arm's half.
    #[error(
        "the {arm} arm's pen change to colour {color} would enter the other arm's half by {by_mm:.1} mm"
    )]
    PenChangeIntrudes {
        /// `left` or `right`.
        arm: String,
        /// Target colour.
        color: usize,
        /// How far past the middle line the pen tip would go (mm).
        by_mm: f64,
    },
    /// A parameter of the run (scheduler, verification, trace, scripts) is out of range: a
    /// [`ld_kin::check::Invalid`] (the reason reads `must be … (got X)`), or one the
    /// scheduler cannot work with.
    #[error("scheduler parameter {name}: {reason}")]
    Param {
        /// Parameter name.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The two arms stand where each one's next stroke meets the other, and neither can make
    /// room: with a smaller arm margin (or the bases further apart) they could pass.
    #[error(
        "the arms block each other: {left}; {right}; they stand {gap_mm:.0} mm apart and need {need_mm:.0} mm (safety.arm_margin_mm plus the scheduler's sampling tolerance): lower safety.arm_margin_mm, or set arms.<side>.base_origin_m further apart"
    )]
    Blocked {
        /// The left arm's state: what it did last, where its pen tip is, its next stroke.
        left: String,
        /// The right arm's state.
        right: String,
        /// How far apart they stand (mm, between the zones the scheduler reserves).
        gap_mm: f64,
        /// How far apart the scheduler keeps them (mm).
        need_mm: f64,
    },
    /// An arm's program cannot be cut into parts of the requested size: it moves more often
    /// than that without stopping where a part could end.
    #[error(
        "{file} has {moves} moves, more than {max_moves}: no place where the arm stops to cut it"
    )]
    PartTooLong {
        /// `left` or `right`.
        arm: String,
        /// The part's file name (`left.003.script`).
        file: String,
        /// Its motion statements.
        moves: usize,
        /// The most a part may hold.
        max_moves: usize,
    },
    /// Verification found the arms (or an arm and the table/canvas) closer than allowed.
    #[error(
        "unsafe run: {what} {distance_mm:.1} mm apart (required {required_mm:.1} mm) at t = {time_s:.3} s, near world ({x:.3}, {y:.3}, {z:.3}) m; {violations} of the verified samples violate it (after {rounds} rounds of serialising strokes)"
    )]
    Unsafe {
        /// The pair, e.g. `left_wrist_3_link and right_wrist_3_link`, or `left_forearm_link and the table`.
        what: String,
        /// Their distance (surface to surface, mm; negative = overlap).
        distance_mm: f64,
        /// The required clearance (mm).
        required_mm: f64,
        /// When (s from the start of the run).
        time_s: f64,
        /// Where (world, m).
        x: f64,
        /// Where (world, m).
        y: f64,
        /// Where (world, m).
        z: f64,
        /// Samples in violation.
        violations: usize,
        /// Scheduling rounds tried.
        rounds: usize,
    },
    /// A run folder that cannot be executed as planned: a file of it missing or unreadable,
    /// edited since `ld-cli run` wrote it, of another run, or made for another cell.
    #[error("{file}: {reason}")]
    RunFolder {
        /// The file concerned (its path).
        file: String,
        /// What differs.
        reason: String,
    },
    /// A URScript program that is not of the form the motion model reads
    /// ([`crate::motion`]): the file, the line and what is wrong.
    #[error("{file} line {line}: {reason}")]
    Script {
        /// The program's file name (`left.002.script`).
        file: String,
        /// The line (1-based).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// What a controller would run of the exported programs strays from the verified run
    /// ([`crate::motion`]): beyond the distance allowed from the verified trajectory, out of
    /// its window's reserved zone, or a move the controller would not run as written.
    #[error(
        "{arm} arm, {file} {unit} {line}: {what}: {distance_mm:.2} mm, at most {limit_mm:.2} mm"
    )]
    MotionStrays {
        /// `left` or `right`.
        arm: String,
        /// The program (`left.002.script`, `executor/left.json`).
        file: String,
        /// `line` (a script's) or `step` (an executor program's).
        unit: &'static str,
        /// The line or step, 1-based.
        line: usize,
        /// What strays, e.g. `the movej chord strays from the verified trajectory`.
        what: String,
        /// How far (mm).
        distance_mm: f64,
        /// How far it may (mm).
        limit_mm: f64,
    },
    /// A resume inside a part ([`crate::urscript::resume`]): the arm stands farther from
    /// every point of the path of the window it stopped in than it may.
    #[error(
        "the {arm} arm was moved off its path: {distance_rad:.3} rad from every point of part {part}'s path after window {window} (at most {limit_rad} rad): jog it back onto that path, then resume again"
    )]
    OffPath {
        /// `left` or `right`.
        arm: String,
        /// The part (1-based).
        part: usize,
        /// The arm's count of finished windows.
        window: usize,
        /// How far the nearest point of the path is (rad, the largest joint difference).
        distance_rad: f64,
        /// How far it may be (rad).
        limit_rad: f64,
    },
    /// Writing an output (run.mcap, a script) failed.
    #[error("writing {what}: {reason}")]
    Write {
        /// Which output.
        what: String,
        /// Why.
        reason: String,
    },
}

impl SchedError {
    /// Wraps a kinematics error with its context.
    pub fn kin(context: impl Into<String>, source: KinError) -> Self {
        Self::Kin {
            context: context.into(),
            source,
        }
    }

    /// `true` if the error comes from the input (plan, cell) rather than from a bug or I/O:
    /// the CLI exits with code 2 for these.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Self::Write { .. })
    }
}

/// A range check of a parameter that failed.
impl From<ld_kin::check::Invalid<&'static str>> for SchedError {
    fn from(e: ld_kin::check::Invalid<&'static str>) -> Self {
        Self::Param {
            name: e.key,
            reason: e.reason,
        }
    }
}

/// `Result` with [`SchedError`].
pub type Result<T, E = SchedError> = std::result::Result<T, E>;
