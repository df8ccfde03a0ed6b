//! Collision verification over the whole timeline, at the cell's sampling interval (10 ms by
//! default): both arms' capsules (URDF collision cylinders and the pen, [`crate::body`])
//! against each other (arm–arm, at least the cell's arm margin apart), against the table
//! plane and against the canvas rectangle (at least `table_margin_mm` above them; the parts
//! mounted on the table are left out of the table check, and the pen is left out while it
//! is meant to touch: drawing, and putting a pen into or taking it out of its slot).
//! Distances are exact segment–segment / segment–rectangle distances in f64 minus the radii
//! ([`crate::capsules`]); parry's f32 GJK is not used for the decision.

use std::collections::BTreeSet;

use ld_kin::{Placement, Pose, Side};
use nalgebra::{Point3, Vector3};

use crate::body::ArmBody;
use crate::capsules::{Capsule, segment_rectangle_distance};
use crate::error::{Result, SchedError};
use crate::timeline::{Activity, ArmTimeline, RackStep, Timeline};

/// Default clearance above the table and the canvas (mm).
pub const TABLE_MARGIN_MM: f64 = 5.0;

/// Parameters of the verification.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyParams {
    /// Minimum distance between the two arms' shapes (mm).
    pub arm_margin_mm: f64,
    /// Minimum distance of the arms above the table and the canvas (mm).
    pub table_margin_mm: f64,
    /// Sampling interval (s).
    pub sample_interval_s: f64,
    /// Height of the table top in the world (m).
    pub table_z_m: f64,
}

impl VerifyParams {
    /// The cell's margin and sampling interval; 5 mm above the table, the table at the
    /// canvas's height.
    pub fn for_placement(placement: &Placement) -> Self {
        let c = placement.cell();
        Self {
            arm_margin_mm: c.safety.arm_margin_mm,
            table_margin_mm: TABLE_MARGIN_MM,
            sample_interval_s: c.safety.sample_interval_s,
            table_z_m: c.canvas.origin_m[2],
        }
    }
}

/// Which check.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Check {
    /// Between the two arms.
    ArmArm,
    /// An arm and the table.
    ArmTable,
    /// An arm and the canvas.
    ArmCanvas,
}

impl Check {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Self::ArmArm => "arm-arm",
            Self::ArmTable => "arm-table",
            Self::ArmCanvas => "arm-canvas",
        }
    }
}

/// The closest approach found by one check.
#[derive(Debug, Clone, PartialEq)]
pub struct Closest {
    /// Surface distance (mm; negative = overlap).
    pub distance_mm: f64,
    /// When (s).
    pub time_s: f64,
    /// Which shapes, e.g. `left_wrist_2_link / right_wrist_2_link`.
    pub what: String,
    /// Where (world, m): the midpoint of the closest points (or the lowest point for the
    /// table and canvas).
    pub point_m: [f64; 3],
}

impl Closest {
    fn none() -> Self {
        Self {
            distance_mm: f64::INFINITY,
            time_s: 0.0,
            what: String::new(),
            point_m: [0.0; 3],
        }
    }
}

/// What verification found.
#[derive(Debug, Clone, PartialEq)]
pub struct VerifyReport {
    /// Time samples checked.
    pub samples: usize,
    /// Sampling interval (s).
    pub sample_interval_s: f64,
    /// Closest approach between the arms.
    pub arm_arm: Closest,
    /// Closest approach of an arm to the table.
    pub arm_table: Closest,
    /// Closest approach of an arm to the canvas.
    pub arm_canvas: Closest,
    /// Samples in violation, per check.
    pub violations: usize,
    /// The worst violation (by how much it misses its margin), if any, with its check.
    pub worst: Option<(Check, Closest, f64)>,
    /// Strokes active (or next) for either arm at violating samples.
    pub offending_strokes: BTreeSet<usize>,
}

impl VerifyReport {
    /// `Ok` if nothing violates; else [`SchedError::Unsafe`] naming the worst case.
    pub fn check(&self, rounds: usize) -> Result<()> {
        match &self.worst {
            None => Ok(()),
            Some((check, c, required)) => Err(SchedError::Unsafe {
                what: format!("{} ({})", c.what, check.name()),
                distance_mm: c.distance_mm,
                required_mm: *required,
                time_s: c.time_s,
                x: c.point_m[0],
                y: c.point_m[1],
                z: c.point_m[2],
                violations: self.violations,
                rounds,
            }),
        }
    }
}

/// Whether the pen is meant to touch (left out of the table and canvas checks).
fn pen_touches(a: &Activity) -> bool {
    matches!(
        a,
        Activity::Stroke { .. }
            | Activity::Rack {
                step: RackStep::Pick | RackStep::Place | RackStep::Lift,
                ..
            }
    )
}

/// The stroke an arm is at (or heading to) in segment `i`.
fn stroke_near(arm: &ArmTimeline, i: usize) -> Option<usize> {
    arm.segments[i..]
        .iter()
        .find_map(|s| s.activity.stroke())
        .or_else(|| {
            arm.segments[..i]
                .iter()
                .rev()
                .find_map(|s| s.activity.stroke())
        })
}

struct Canvas {
    origin: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    normal: Vector3<f64>,
}

/// Verifies `timeline`: every sample from t = 0 to the makespan, split over the available
/// cores.
pub fn verify(
    timeline: &Timeline,
    placement: &Placement,
    params: &VerifyParams,
) -> Result<VerifyReport> {
    let dt = params.sample_interval_s;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SchedError::Param {
            name: "sample_interval_s",
            reason: format!("must be a finite number > 0 (got {dt})"),
        });
    }
    let makespan = timeline.makespan_s();
    let n = (makespan / dt).ceil() as usize + 1;
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .clamp(1, 8)
        .min(n.div_ceil(2000).max(1));
    let per = n.div_ceil(threads);
    let parts: Vec<VerifyReport> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|i| {
                let (k0, k1) = (i * per, ((i + 1) * per).min(n));
                scope.spawn(move || verify_range(timeline, placement, params, k0, k1))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    });
    let mut it = parts.into_iter();
    let mut report = it
        .next()
        .unwrap_or_else(|| verify_range(timeline, placement, params, 0, 0));
    for r in it {
        for (mine, theirs) in [
            (&mut report.arm_arm, r.arm_arm),
            (&mut report.arm_table, r.arm_table),
            (&mut report.arm_canvas, r.arm_canvas),
        ] {
            if theirs.distance_mm < mine.distance_mm {
                *mine = theirs;
            }
        }
        report.violations += r.violations;
        report.offending_strokes.extend(r.offending_strokes);
        let miss = |w: &Option<(Check, Closest, f64)>| {
            w.as_ref().map_or(0.0, |(_, c, req)| req - c.distance_mm)
        };
        if miss(&r.worst) > miss(&report.worst) {
            report.worst = r.worst;
        }
    }
    report.samples = n;
    Ok(report)
}

/// Verifies samples `k0..k1`.
fn verify_range(
    timeline: &Timeline,
    placement: &Placement,
    params: &VerifyParams,
    k0: usize,
    k1: usize,
) -> VerifyReport {
    let dt = params.sample_interval_s;
    let makespan = timeline.makespan_s();
    let mut bodies = [
        ArmBody::new(placement, Side::Left),
        ArmBody::new(placement, Side::Right),
    ];
    let c = placement.cell();
    let wfc: &Pose = placement.world_from_canvas();
    let canvas = Canvas {
        origin: wfc.translation.vector,
        u: wfc.rotation * Vector3::x() * (c.canvas.width_mm * 1e-3),
        v: wfc.rotation * Vector3::y() * (c.canvas.height_mm * 1e-3),
        normal: wfc.rotation * Vector3::z(),
    };
    let arm_margin = params.arm_margin_mm * 1e-3;
    let table_margin = params.table_margin_mm * 1e-3;
    let mut caps: [Vec<Capsule>; 2] = [Vec::new(), Vec::new()];
    let t_start = (k0 as f64 * dt).min(makespan);
    let mut cursor = [
        timeline.arm(Side::Left).segment_at(t_start).unwrap_or(0),
        timeline.arm(Side::Right).segment_at(t_start).unwrap_or(0),
    ];
    let mut report = VerifyReport {
        samples: k1.saturating_sub(k0),
        sample_interval_s: dt,
        arm_arm: Closest::none(),
        arm_table: Closest::none(),
        arm_canvas: Closest::none(),
        violations: 0,
        worst: None,
        offending_strokes: BTreeSet::new(),
    };
    let mut worst_miss = 0.0;
    // the segment whose standstill capsules `caps` holds, per arm
    let mut held: [Option<usize>; 2] = [None, None];
    let mut touching = [false; 2];
    for k in k0..k1 {
        let t = (k as f64 * dt).min(makespan);
        for side in Side::BOTH {
            let i = side.index();
            let arm = timeline.arm(side);
            let segs = &arm.segments;
            while cursor[i] + 1 < segs.len() && segs[cursor[i] + 1].t0_s <= t {
                cursor[i] += 1;
            }
            // an arm standing still (a wait, or done before the other) keeps its capsules
            let still = segs.is_empty()
                || !segs[cursor[i]].moving()
                || t >= segs[cursor[i]].t1_s() && cursor[i] + 1 == segs.len();
            if still && held[i] == Some(cursor[i]) {
                continue;
            }
            let q = if segs.is_empty() {
                arm.q0
            } else {
                touching[i] = pen_touches(&segs[cursor[i]].activity);
                segs[cursor[i]].q_at(t)
            };
            bodies[i].capsules_into(placement, &q, &mut caps[i]);
            held[i] = still.then_some(cursor[i]);
        }
        let mut violated = false;
        let mut consider = |check: Check,
                            d: f64,
                            required: f64,
                            what: &dyn Fn() -> String,
                            point: &dyn Fn() -> [f64; 3],
                            report: &mut VerifyReport| {
            let best = match check {
                Check::ArmArm => &mut report.arm_arm,
                Check::ArmTable => &mut report.arm_table,
                Check::ArmCanvas => &mut report.arm_canvas,
            };
            if d < best.distance_mm * 1e-3 {
                *best = Closest {
                    distance_mm: d * 1e3,
                    time_s: t,
                    what: what(),
                    point_m: point(),
                };
            }
            if d < required {
                violated = true;
                let miss = required - d;
                if miss > worst_miss {
                    worst_miss = miss;
                    report.worst = Some((
                        check,
                        Closest {
                            distance_mm: d * 1e3,
                            time_s: t,
                            what: what(),
                            point_m: point(),
                        },
                        required * 1e3,
                    ));
                }
            }
        };
        // arm–arm
        for (ia, ca) in caps[0].iter().enumerate() {
            let ma = (ca.a + ca.b) * 0.5;
            let ha = 0.5 * (ca.b - ca.a).norm() + ca.radius_m;
            for (ib, cb) in caps[1].iter().enumerate() {
                let mb = (cb.a + cb.b) * 0.5;
                let hb = 0.5 * (cb.b - cb.a).norm() + cb.radius_m;
                let lower = (ma - mb).norm() - ha - hb;
                if lower >= arm_margin && lower * 1e3 >= report.arm_arm.distance_mm {
                    continue;
                }
                let d = ca.distance(cb);
                consider(
                    Check::ArmArm,
                    d,
                    arm_margin,
                    &|| {
                        format!(
                            "{} / {}",
                            bodies[0].parts[ia].name, bodies[1].parts[ib].name
                        )
                    },
                    &|| ca.closest_midpoint(cb).into(),
                    &mut report,
                );
            }
        }
        // arm–table and arm–canvas
        for side in Side::BOTH {
            let i = side.index();
            for (ip, cp) in caps[i].iter().enumerate() {
                let part = &bodies[i].parts[ip];
                if part.pen && touching[i] {
                    continue;
                }
                if !part.mounted {
                    let d = cp.height_above(params.table_z_m);
                    consider(
                        Check::ArmTable,
                        d,
                        table_margin,
                        &|| format!("{} / the table", part.name),
                        &|| {
                            if cp.a.z < cp.b.z {
                                cp.a.into()
                            } else {
                                cp.b.into()
                            }
                        },
                        &mut report,
                    );
                }
                // the canvas: its plane distance is a lower bound of the rectangle distance
                let plane = (cp.a - canvas.origin)
                    .dot(&canvas.normal)
                    .min((cp.b - canvas.origin).dot(&canvas.normal))
                    - cp.radius_m;
                if plane >= table_margin && plane * 1e3 >= report.arm_canvas.distance_mm {
                    continue;
                }
                let (d, p) =
                    segment_rectangle_distance(&cp.a, &cp.b, &canvas.origin, &canvas.u, &canvas.v);
                consider(
                    Check::ArmCanvas,
                    d - cp.radius_m,
                    table_margin,
                    &|| format!("{} / the canvas", part.name),
                    &|| p.into(),
                    &mut report,
                );
            }
        }
        if violated {
            report.violations += 1;
            for side in Side::BOTH {
                let arm = timeline.arm(side);
                if !arm.segments.is_empty()
                    && let Some(s) = stroke_near(arm, cursor[side.index()])
                {
                    report.offending_strokes.insert(s);
                }
            }
        }
    }
    report
}

/// World position of a canvas-mm point (for reporting).
pub fn canvas_point_world(placement: &Placement, p_mm: [f64; 2]) -> Point3<f64> {
    placement.world_from_canvas_mm(p_mm, 0.0)
}
