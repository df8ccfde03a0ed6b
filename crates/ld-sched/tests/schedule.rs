//! Properties of the scheduler on random small plans with the built-in cell: every stroke is
//! drawn exactly once, by the arm it is assigned to, in plan order per arm up to the bounded
//! look-ahead; the two arms'
//! reserved zones never overlap in time; shared strokes are drawn while the other arm stands
//! still; the verified run is safe. And the verification is honest: raising the margin until
//! it exceeds the minimum separation makes it report a violation, at that distance.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::sync::OnceLock;

use ld_core::{Plan, PlanParams, Stroke};
use ld_kin::{PerArm, Placement, Side};
use ld_sched::body::ArmBody;
use ld_sched::handshake::{SyncPoint, Window, sync_points, sync_points_where, windows};
use ld_sched::scheduler::{Overrides, look_ahead_window};
use ld_sched::zones::{Cuts, Zone};
use ld_sched::{Activity, RunParams, SchedError, Segment, schedule, verify};
use proptest::prelude::*;

fn base_plan() -> &'static Plan {
    static PLAN: OnceLock<Plan> = OnceLock::new();
    PLAN.get_or_init(|| {
        let scene = ld_core::synthetic::scene(64, 64);
        let params = PlanParams {
            n: 24,
            k: Some(3),
            // the paper's strokes: with fitted ones the arms block each other at clearance 0
            stroke_method: ld_core::strokes::StrokeMethod::Plain,
            ..PlanParams::default()
        };
        ld_core::plan_scene(&scene, &params, &mut |_, _, _| {})
            .unwrap()
            .plan
    })
}

fn placement() -> &'static Placement {
    static P: OnceLock<Placement> = OnceLock::new();
    P.get_or_init(|| Placement::default_cell().unwrap())
}

fn plan_with(strokes: Vec<(Vec<[f32; 2]>, usize)>) -> Plan {
    let mut plan = base_plan().clone();
    let palette = plan.meta.palette.clone();
    plan.strokes = strokes
        .into_iter()
        .enumerate()
        .map(|(i, (points, color))| Stroke {
            index: i,
            points,
            width_px: 2.0,
            color: color % palette.len(),
            rgb: palette[color % palette.len()],
            segment: 1,
            frame: 0,
            depth_bin: 0,
        })
        .collect();
    plan.meta.n = plan.strokes.len();
    plan
}

/// An arm's segments, and a wait where it ended until the other arm is done too.
fn with_final_standstill(sched: &ld_sched::Schedule, side: Side) -> Vec<Segment> {
    let p = placement();
    let arm = sched.timeline.arm(side);
    let mut segs = arm.segments.clone();
    let end = sched.timeline.makespan_s();
    let t = arm.end_s();
    if t < end - 1e-9 {
        let q = arm.q_end();
        let caps = ArmBody::new(p, side).capsules(p, &q);
        let zone = Zone::of_pose(&Cuts::for_capsules(&caps), &caps, 0.0, end - t);
        segs.push(Segment {
            t0_s: t,
            duration_s: end - t,
            activity: Activity::Wait,
            path: None,
            q_start: q,
            shared: false,
            clearance_mm: 0.0,
            zones: vec![zone],
        });
    }
    segs
}

fn strokes_strategy() -> impl Strategy<Value = Vec<(Vec<[f32; 2]>, usize)>> {
    let point = (0.0f32..64.0, 0.0f32..64.0).prop_map(|(x, y)| [x, y]);
    let stroke = (
        point,
        proptest::collection::vec((-4.0f32..4.0, -4.0f32..4.0), 0..5),
        0usize..3,
    )
        .prop_map(|(p0, steps, color)| {
            let mut pts = vec![p0];
            for (dx, dy) in steps {
                let l = pts[pts.len() - 1];
                pts.push([(l[0] + dx).clamp(0.0, 64.0), (l[1] + dy).clamp(0.0, 64.0)]);
            }
            (pts, color)
        });
    proptest::collection::vec(stroke, 1..9)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 10, .. ProptestConfig::default() })]

    #[test]
    fn every_stroke_once_in_order_and_zones_never_shared(strokes in strokes_strategy(), band in prop_oneof![Just(0.0f64), Just(30.0f64)]) {
        let plan = plan_with(strokes);
        let p = placement();
        let mut params = RunParams::for_placement(p);
        params.sched.centre_band_mm = band;
        let sched = schedule(&plan, p, &params.sched, &Overrides::default()).unwrap();
        // every stroke exactly once, by its arm, in plan order per arm but for the
        // look-ahead: a stroke drawn before an earlier one of its arm has that one's pen, and
        // at most the plan's look-ahead window are drawn ahead of it
        let mut seen = vec![0usize; plan.strokes.len()];
        for side in Side::BOTH {
            let arm = sched.timeline.arm(side);
            let mut t = 0.0;
            let mut order = Vec::new();
            for seg in &arm.segments {
                prop_assert!((seg.t0_s - t).abs() < 1e-9, "segments back to back");
                t = seg.t1_s();
                if let Activity::Stroke { stroke } = seg.activity {
                    seen[stroke] += 1;
                    prop_assert_eq!(sched.assignments[stroke].side, side);
                    order.push(stroke);
                }
            }
            let mut mine = order.clone();
            mine.sort_unstable();
            for (p, &s) in order.iter().enumerate() {
                let done = &order[..p];
                let Some(&e) = mine.iter().find(|k| !done.contains(k)) else { continue };
                if s > e {
                    prop_assert_eq!(plan.strokes[s].color, plan.strokes[e].color, "{} ahead of {}", s, e);
                    let ahead = done.iter().filter(|&&k| k > e).count() + 1;
                    let window = look_ahead_window(plan.meta.parameters.group_colors);
                    prop_assert!(ahead <= window, "{} strokes ahead of {}", ahead, e);
                }
            }
        }
        prop_assert!(seen.iter().all(|&n| n == 1), "{:?}", seen);
        // reserved zones: any two windows of the two arms that overlap in time (an arm that
        // is done stands where it ended) are at least the clearance apart; a shared stroke
        // never overlaps a motion
        let c = params.sched.clearance_mm;
        let (l, r) = (with_final_standstill(&sched, Side::Left), with_final_standstill(&sched, Side::Right));
        for a in &l {
            for b in &r {
                let overlap = a.t0_s < b.t1_s() - 1e-9 && b.t0_s < a.t1_s() - 1e-9;
                if !overlap {
                    continue;
                }
                for za in &a.zones {
                    for zb in &b.zones {
                        let (a0, a1) = (a.t0_s + za.t0_s, a.t0_s + za.t1_s);
                        let (b0, b1) = (b.t0_s + zb.t0_s, b.t0_s + zb.t1_s);
                        if a0 < b1 - 1e-9 && b0 < a1 - 1e-9 {
                            prop_assert!(za.clear_of(zb, 1e-3 * c),
                                "zones {:.0} mm apart: left {:?}, right {:?}, at {:.3}..{:.3} s",
                                1e3 * za.gap(zb), a.activity, b.activity, a0.max(b0), a1.min(b1));
                        }
                    }
                }
                if a.shared && matches!(a.activity, Activity::Stroke { .. }) {
                    prop_assert!(!b.moving(), "the other arm moves during shared stroke");
                }
                if b.shared && matches!(b.activity, Activity::Stroke { .. }) {
                    prop_assert!(!a.moving(), "the other arm moves during shared stroke");
                }
            }
        }
        // and the run is safe
        let report = verify(&sched.timeline, p, &params.verify).unwrap();
        prop_assert!(report.worst.is_none(), "{:?}", report.worst);
        prop_assert!(report.arm_arm.distance_mm >= params.verify.arm_margin_mm);
    }
}

#[test]
fn raising_the_margin_until_a_violation_is_reported() {
    let plan = base_plan();
    let p = placement();
    let params = RunParams::for_placement(p);
    let sched = schedule(plan, p, &params.sched, &Overrides::default()).unwrap();
    let mut vp = params.verify.clone();
    let report = verify(&sched.timeline, p, &vp).unwrap();
    assert!(report.worst.is_none());
    let min_sep = report.arm_arm.distance_mm;
    assert!(min_sep >= vp.arm_margin_mm, "{min_sep}");
    let mut margin = vp.arm_margin_mm;
    loop {
        margin += 5.0;
        vp.arm_margin_mm = margin;
        let r = verify(&sched.timeline, p, &vp).unwrap();
        if margin <= min_sep {
            assert!(
                r.worst.is_none(),
                "violation reported below the minimum separation"
            );
            continue;
        }
        let err = r.check(1).unwrap_err();
        match &err {
            SchedError::Unsafe {
                distance_mm,
                required_mm,
                ..
            } => {
                assert!(*distance_mm <= min_sep + 1e-9 && *distance_mm < *required_mm);
                assert_eq!(*required_mm, margin);
            }
            other => panic!("{other}"),
        }
        assert!(err.to_string().contains("arm-arm"), "{err}");
        break;
    }
    // the whole run with the cell's margin raised past what the arms can keep: an error,
    // never a silently written result
    let mut cell = p.cell().clone();
    cell.safety.arm_margin_mm = 5000.0;
    let p2 = Placement::new(&cell).unwrap();
    let e = ld_sched::run(plan, &p2, &RunParams::for_placement(&p2)).unwrap_err();
    assert!(e.is_bad_input(), "{e}");
}

#[test]
fn verification_serialises_strokes_when_the_scheduler_lets_the_arms_too_close() {
    // a scheduler that ignores the arms' sizes (no clearance) against a verification margin
    // well past it (with the slim fitted shapes and tilted pens the cell's own margin holds)
    let plan = base_plan();
    let p = placement();
    let mut params = RunParams::for_placement(p);
    params.sched.clearance_mm = 0.0;
    params.verify.arm_margin_mm = 100.0;
    params.max_rounds = 6;
    params.single_arm = false;
    match ld_sched::run(plan, p, &params) {
        Ok(run) => {
            assert!(
                run.rounds > 1 && run.serialised > 0,
                "rounds {}",
                run.rounds
            );
            assert!(run.report.worst.is_none());
        }
        Err(SchedError::Unsafe { rounds, .. }) => assert_eq!(rounds, 6),
        Err(e) => panic!("{e}"),
    }
}

fn wide_cell() -> Placement {
    let cell = ld_kin::Cell::from_toml_str(include_str!("../cells/wide.toml")).unwrap();
    Placement::new(&cell).unwrap()
}

#[test]
fn arms_draw_at_the_same_canvas_x_at_once_when_their_bodies_are_apart() {
    // left strokes just left of the middle line at the top, right strokes just right of it
    // at the bottom (the 64 px image on the 560 mm canvas: 8.75 mm per px): the pens are
    // ~50 mm apart in x but ~450 mm apart in y, so the arms can draw together — a claim
    // along canvas x alone would make them take turns
    let p = wide_cell();
    let mut strokes = Vec::new();
    for k in 0..6 {
        let y = 3.0 + k as f32;
        strokes.push((vec![[28.0, y], [30.0, y]], 0));
        strokes.push((vec![[34.0, 60.0 - k as f32], [36.0, 60.0 - k as f32]], 0));
    }
    let plan = plan_with(strokes);
    let mut params = RunParams::for_placement(&p);
    // each arm its half (else the arm holding the pen draws the whole band of this small plan)
    params.sched.band_by_pen = false;
    let sched = schedule(&plan, &p, &params.sched, &Overrides::default()).unwrap();
    let drawing = |side: Side| -> Vec<(f64, f64)> {
        sched
            .timeline
            .arm(side)
            .segments
            .iter()
            .filter(|s| matches!(s.activity, Activity::Stroke { .. }))
            .map(|s| (s.t0_s, s.t1_s()))
            .collect()
    };
    let (l, r) = (drawing(Side::Left), drawing(Side::Right));
    assert_eq!((l.len(), r.len()), (6, 6));
    let mut together = 0.0;
    for a in &l {
        for b in &r {
            together += (a.1.min(b.1) - a.0.max(b.0)).max(0.0);
        }
    }
    let left_total: f64 = l.iter().map(|a| a.1 - a.0).sum();
    assert!(
        together > 0.5 * left_total,
        "drawing together {together:.1} s of {left_total:.1} s"
    );
    let report = verify(&sched.timeline, &p, &params.verify).unwrap();
    assert!(report.worst.is_none(), "{:?}", report.worst);
}

/// Runs both arms' windows with real durations `factor × planned` (waits take no time of
/// their own: an arm only stands still at a sync point until the other arm reports enough),
/// following the sync points exactly as the URScript programs do. Returns the real
/// intervals of every window per arm, or `None` on a deadlock.
fn execute(
    windows: &PerArm<Vec<Window>>,
    waits: &PerArm<Vec<bool>>,
    points: &PerArm<Vec<SyncPoint>>,
    factor: &dyn Fn(Side, usize) -> f64,
) -> Option<PerArm<Vec<(f64, f64)>>> {
    let n = windows.as_ref().map(Vec::len);
    let mut next: PerArm<usize> = PerArm::default(); // next window to start
    let mut running: PerArm<Option<f64>> = PerArm::default(); // real end of the window under way
    let mut reported: PerArm<usize> = PerArm::default();
    let mut real = n.map(|n| vec![(0.0, 0.0); n]);
    let sync_at = |a: Side, w: usize| points[a].iter().find(|p| p.window == w);
    let mut t = 0.0;
    loop {
        let mut progressed = true;
        while progressed {
            progressed = false;
            for a in Side::BOTH {
                if running[a].is_some() {
                    continue;
                }
                let w = next[a];
                if let Some(p) = sync_at(a, w) {
                    if p.window > reported[a] {
                        reported[a] = p.window;
                        progressed = true;
                    }
                    if reported[a.other()] < p.need {
                        continue;
                    }
                }
                if w == n[a] {
                    continue;
                }
                let win = windows[a][w];
                let d = if waits[a][w] {
                    0.0
                } else {
                    (win.t1_s - win.t0_s) * factor(a, w)
                };
                real[a][w] = (t, t + d);
                running[a] = Some(t + d);
                progressed = true;
                if d == 0.0 {
                    running[a] = None;
                    next[a] += 1;
                }
            }
        }
        // the next window to end
        let Some((a, end)) = Side::BOTH
            .into_iter()
            .filter_map(|a| running[a].map(|e| (a, e)))
            .min_by(|x, y| x.1.total_cmp(&y.1))
        else {
            return (next == n).then_some(real);
        };
        t = end;
        running[a] = None;
        next[a] += 1;
    }
}

/// `true` when the zones of left window `l` and right window `r` are not clear of each other
/// at the clearance the schedule was made with (checked here without the handshake's own
/// test, `handshake::conflict`, which also keeps shared strokes from any motion).
fn zones_meet(tl: &ld_sched::Timeline, l: &Window, r: &Window) -> bool {
    let (a, b) = (
        &tl.arms.left.segments[l.segment],
        &tl.arms.right.segments[r.segment],
    );
    match (a.zones.get(l.zone), b.zones.get(r.zone)) {
        (Some(za), Some(zb)) => !za.clear_of(zb, 1e-3 * a.clearance_mm.max(b.clearance_mm)),
        _ => true,
    }
}

/// Pairs of windows (left, right) under way at the same real time whose zones meet
/// ([`zones_meet`]).
fn conflicting_together(
    tl: &ld_sched::Timeline,
    w: &PerArm<Vec<Window>>,
    real: &PerArm<Vec<(f64, f64)>>,
) -> Vec<String> {
    let mut bad = Vec::new();
    let mut j0 = 0;
    for (i, &(a0, a1)) in real.left.iter().enumerate() {
        if a1 <= a0 {
            continue;
        }
        while j0 < real.right.len() && real.right[j0].1 <= a0 {
            j0 += 1;
        }
        for (j, &(b0, b1)) in real.right.iter().enumerate().skip(j0) {
            if b0 >= a1 {
                break;
            }
            if b1 <= b0 || b1 <= a0 {
                continue;
            }
            let (l, r) = (w.left[i], w.right[j]);
            if zones_meet(tl, &l, &r) {
                bad.push(format!(
                    "left window {i} (planned {:.2}..{:.2}) and right window {j} (planned {:.2}..{:.2}) run together at {:.2} s",
                    l.t0_s, l.t1_s, r.t0_s, r.t1_s, a0.max(b0)
                ));
            }
        }
    }
    bad
}

/// A two-arm run of `strokes` on the wide cell.
fn two_arm_run(strokes: Vec<(Vec<[f32; 2]>, usize)>) -> ld_sched::Run {
    let plan = plan_with(strokes);
    let p = wide_cell();
    let mut params = RunParams::for_placement(&p);
    params.single_arm = false;
    params.arms = ld_sched::Arms::Both;
    // each arm its half: on plans this small one arm would draw the whole band with the pen
    // it holds, and the arms would seldom meet
    params.sched.band_by_pen = false;
    ld_sched::run(&plan, &p, &params).unwrap()
}

/// Windows and which of them stand still.
fn windows_and_waits(tl: &ld_sched::Timeline) -> (PerArm<Vec<Window>>, PerArm<Vec<bool>>) {
    let w = PerArm::from_fn(|side| windows(tl.arm(side)));
    let waits = PerArm::from_fn(|side| {
        w[side]
            .iter()
            .map(|x| !tl.arm(side).segments[x.segment].moving())
            .collect::<Vec<_>>()
    });
    (w, waits)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, .. ProptestConfig::default() })]

    #[test]
    fn the_handshake_keeps_conflicting_windows_apart_whatever_the_real_speeds(
        strokes in strokes_strategy(),
        speeds in proptest::collection::vec(0.2f64..4.0, 64),
    ) {
        // a random plan, and one where the arms meet near the middle line
        let run = two_arm_run(strokes);
        for tl in [&run.schedule.timeline, &middle_run().schedule.timeline] {
            let (w, waits) = windows_and_waits(tl);
            let points = sync_points(tl);
            let factor = |a: Side, i: usize| speeds[(i * 7 + a.index() * 31) % speeds.len()];
            let real = execute(&w, &waits, &points, &factor);
            prop_assert!(real.is_some(), "deadlock");
            let real = real.unwrap();
            // no two windows under way at the same real time have zones that meet
            let bad = conflicting_together(tl, &w, &real);
            prop_assert!(bad.is_empty(), "{}", bad.join("\n"));
        }
    }
}

/// Short strokes on both sides of the middle line: the arms take turns near it.
fn middle_run() -> &'static ld_sched::Run {
    static RUN: OnceLock<ld_sched::Run> = OnceLock::new();
    RUN.get_or_init(|| {
        two_arm_run(
            (0..16)
                .map(|i| {
                    let x = if i % 2 == 0 { 28.0 } else { 35.0 };
                    let y = 6.0 + (i / 2) as f32 * 7.0;
                    (vec![[x, y], [x + 1.0, y + 3.0]], 0)
                })
                .collect(),
        )
    })
}

#[test]
fn without_the_conflict_test_conflicting_windows_run_together() {
    // the check above can fail: with every pair taken as clear nothing waits, and a slow
    // arm is overtaken by the other where they meet
    let tl = &middle_run().schedule.timeline;
    let (w, waits) = windows_and_waits(tl);
    let points = sync_points(tl);
    let waits_for = |side: Side| points[side].iter().filter(|p| p.need > 0).count();
    assert!(
        waits_for(Side::Left) + waits_for(Side::Right) > 0,
        "nothing waits"
    );
    let mut found = PerArm::new(0usize, 0usize);
    for (slow, by) in Side::BOTH
        .into_iter()
        .flat_map(|s| [(s, 1.1), (s, 1.3), (s, 1.6)])
    {
        let factor = |a: Side, _: usize| if a == slow { by } else { 1.0 };
        let real = execute(&w, &waits, &points, &factor).expect("no deadlock");
        assert_eq!(conflicting_together(tl, &w, &real), Vec::<String>::new());
        let never = sync_points_where(tl, &|_, _, _| false);
        let real = execute(&w, &waits, &never, &factor).expect("no deadlock");
        found[slow] += conflicting_together(tl, &w, &real).len();
    }
    eprintln!("conflicting pairs under way together without the test: {found:?}");
    assert!(found.left > 0 && found.right > 0, "{found:?}");
}
