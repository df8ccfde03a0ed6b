//! Tests of the scheduler: timelines back to back, pens fetched while waiting, every stroke
//! drawn once by its arm in plan order up to the look-ahead, the clearance kept between
//! windows that overlap in time, shared strokes, one arm alone, and refused parameters.

use super::*;
use crate::testing::{grouped_plan, placement, plan};

fn scheduled(overrides: &Overrides) -> Schedule {
    let p = placement();
    schedule(plan(), p, &SchedParams::for_placement(p), overrides).unwrap()
}

fn default_schedule() -> &'static Schedule {
    static S: std::sync::OnceLock<Schedule> = std::sync::OnceLock::new();
    S.get_or_init(|| scheduled(&Overrides::default()))
}

fn close(a: &Joints, b: &Joints) -> bool {
    (0..ld_kin::JOINTS).all(|j| (a[j] - b[j]).abs() < 1e-9)
}

#[test]
fn the_arm_stands_in_the_slot_while_the_gripper_works() {
    use crate::moves::GRIP_S;
    use crate::timeline::RackStep;
    let mut grips = 0;
    for (side, arm) in default_schedule().timeline.arms.iter() {
        for (i, seg) in arm.segments.iter().enumerate() {
            let Activity::Rack { step, .. } = seg.activity else {
                continue;
            };
            if seg.path.is_none() || !matches!(step, RackStep::Pick | RackStep::Place) {
                continue;
            }
            // right after the pick or place: GRIP_S standing where it ended, then the lift
            let hold = &arm.segments[i + 1];
            assert_eq!(hold.activity, seg.activity, "{side} {i}");
            assert!(hold.path.is_none() && !hold.zones.is_empty());
            assert!((hold.duration_s - GRIP_S).abs() < 1e-12);
            assert!((hold.t0_s - seg.t1_s()).abs() < 1e-9);
            assert!(close(&hold.q_start, &seg.q_at(seg.t1_s())));
            let next = &arm.segments[i + 2].activity;
            assert!(
                matches!(
                    next,
                    Activity::Rack {
                        step: RackStep::Lift,
                        ..
                    }
                ),
                "{side} {i}: {next:?}"
            );
            grips += 1;
        }
    }
    assert!(grips > 2, "{grips} picks and places");
}

#[test]
fn segments_are_back_to_back_and_joint_states_continuous() {
    let sched = default_schedule();
    for side in Side::BOTH {
        let arm = sched.timeline.arm(side);
        assert!(!arm.segments.is_empty(), "{side} arm does nothing");
        let (mut t, mut q) = (0.0, arm.q0);
        for (i, seg) in arm.segments.iter().enumerate() {
            assert!(
                (seg.t0_s - t).abs() < 1e-9,
                "{side} segment {i} starts at {} s, the previous ended at {t} s",
                seg.t0_s
            );
            assert!(seg.duration_s >= 0.0);
            assert!(
                close(&seg.q_start, &q),
                "{side} segment {i} ({:?}) starts at {:?}, the arm was at {q:?}",
                seg.activity,
                seg.q_start
            );
            if let Some(path) = &seg.path {
                assert!(close(&path.q_at(0.0), &seg.q_start));
                assert!((path.duration_s() - seg.duration_s).abs() < 1e-9);
            }
            t = seg.t1_s();
            q = seg.q_at(t);
        }
        // both arms start and end parked
        let park = crate::moves::park_state(placement(), side).unwrap();
        assert!(close(&arm.q0, &park) && close(&arm.q_end(), &park));
    }
}

#[test]
fn an_arm_fetches_its_pen_while_it_waits_for_the_other() {
    // the pen change is granted on its own, as soon as the arm is free: a wait for the
    // other arm comes after the rack visit (above the rack), never before it
    let scene = ld_core::synthetic::scene(128, 128);
    let params = ld_core::PlanParams {
        n: 80,
        k: Some(4),
        ..ld_core::PlanParams::default()
    };
    let plan = ld_core::plan_scene(&scene, &params, &mut |_, _, _| {})
        .unwrap()
        .plan;
    let p = placement();
    let sched = schedule(
        &plan,
        p,
        &SchedParams::for_placement(p),
        &Overrides::default(),
    )
    .unwrap();
    let (mut pen_changes, mut waits) = (0, 0);
    for side in Side::BOTH {
        let segs = &sched.timeline.arm(side).segments;
        waits += segs.iter().filter(|s| s.activity == Activity::Wait).count();
        for w in segs.windows(2) {
            if let Activity::Rack {
                step: crate::timeline::RackStep::ToSlot,
                ..
            } = w[1].activity
            {
                pen_changes += 1;
                assert!(
                    w[0].activity != Activity::Wait,
                    "{side} arm waits {:.2} s at {:.2} s, then changes pens",
                    w[0].duration_s,
                    w[0].t0_s
                );
            }
        }
    }
    assert!(
        pen_changes > 10 && waits > 5,
        "{pen_changes} rack visits, {waits} waits"
    );
}

/// Checks that every stroke of `plan` is drawn once, by the arm it is assigned to, and
/// each arm's strokes in plan order but for the look-ahead: a stroke drawn before an
/// earlier one of its arm lies in the same block as the earliest one not drawn then, and
/// at most the plan's look-ahead window of such strokes are drawn ahead of it at any time.
/// Returns the number of strokes drawn ahead.
fn check_order(sched: &Schedule, plan: &Plan) -> usize {
    let window = look_ahead_window(plan.meta.parameters.group_colors);
    let d = Dispatch::new(
        plan,
        placement(),
        &assign(plan, placement(), 0.0).unwrap(),
        None,
        false,
    )
    .unwrap();
    let n = plan.strokes.len();
    let mut drawn: Vec<Option<Side>> = vec![None; n];
    let mut ahead_total = 0;
    for side in Side::BOTH {
        let order: Vec<usize> = sched
            .timeline
            .arm(side)
            .segments
            .iter()
            .filter_map(|s| match s.activity {
                Activity::Stroke { stroke } => Some(stroke),
                _ => None,
            })
            .collect();
        let mut mine: Vec<usize> = order.clone();
        mine.sort_unstable();
        for (p, &s) in order.iter().enumerate() {
            assert_eq!(drawn[s], None, "stroke {s} drawn twice");
            drawn[s] = Some(side);
            assert_eq!(sched.assignments[s].side, side);
            let done = &order[..p];
            // the arm's earliest stroke not drawn before this one
            let Some(&e) = mine.iter().find(|k| !done.contains(k)) else {
                continue;
            };
            if s > e {
                assert_eq!(d.block(s), d.block(e), "{side}: {s} drawn ahead of {e}");
                let ahead = done.iter().filter(|&&k| k > e).count() + 1;
                assert!(ahead <= window, "{side}: {ahead} ahead of {e}");
                // and among the next strokes of the arm after it
                let pos = |k: usize| mine.iter().position(|&m| m == k).unwrap();
                assert!(pos(s) - pos(e) <= window, "{side}: {s} far after {e}");
                ahead_total += 1;
            }
            let st = sched.stroke_times_s[s];
            let seg = sched
                .timeline
                .arm(side)
                .segments
                .iter()
                .find(|g| g.activity == Activity::Stroke { stroke: s })
                .unwrap();
            assert_eq!((st.start_s, st.end_s), (seg.t0_s, seg.t1_s()));
        }
    }
    assert!(drawn.iter().all(Option::is_some), "{drawn:?}");
    ahead_total
}

#[test]
fn every_stroke_is_drawn_once_by_its_arm_in_plan_order_exactly_without_group_colors() {
    let sched = default_schedule();
    // no look-ahead in a plan not grouped by colour, although the arms wait on it
    assert_eq!(check_order(sched, plan()), 0);
    assert_eq!(sched.drawn_ahead.left + sched.drawn_ahead.right, 0);
    let waited: f64 = Side::BOTH
        .iter()
        .flat_map(|&s| &sched.timeline.arm(s).segments)
        .filter(|g| g.activity == Activity::Wait)
        .map(|g| g.duration_s)
        .sum();
    assert!(waited > 1.0, "{waited} s of waiting");
    // the long colour runs of the grouped plan, taken as a plan not grouped by colour
    let mut runs = grouped_plan().clone();
    runs.meta.parameters.group_colors = false;
    let p = placement();
    let sched = schedule(
        &runs,
        p,
        &SchedParams::for_placement(p),
        &Overrides::default(),
    )
    .unwrap();
    assert_eq!(check_order(&sched, &runs), 0);
    assert_eq!(sched.drawn_ahead.left + sched.drawn_ahead.right, 0);
    // both arms draw on this plan (each its half)
    let sides: Vec<Side> = sched.assignments.iter().map(|a| a.side).collect();
    assert!(sides.contains(&Side::Left) && sides.contains(&Side::Right));
}

fn grouped_schedule(look_ahead: bool) -> Schedule {
    let p = placement();
    let params = SchedParams {
        look_ahead,
        ..SchedParams::for_placement(p)
    };
    schedule(grouped_plan(), p, &params, &Overrides::default()).unwrap()
}

#[test]
fn an_arm_draws_ahead_only_within_its_block_and_bound_and_clear_of_the_other_arm() {
    let sched = grouped_schedule(true);
    let ahead = check_order(&sched, grouped_plan());
    let counted = sched.drawn_ahead.left + sched.drawn_ahead.right;
    assert!(ahead > 3, "{ahead} strokes drawn ahead");
    assert_eq!(ahead, counted);
    // every window of the one arm, those of the strokes drawn ahead too, keeps the
    // clearance from the other arm's windows at the same time
    let need_m = 1e-3 * SchedParams::for_placement(placement()).clearance_mm;
    overlapping_windows(&sched, |a, za, b, zb| {
        assert!(
            za.clear_of(zb, need_m),
            "{:?} / {:?}",
            a.activity,
            b.activity
        );
    });
    // without the look-ahead each arm keeps the plan's order exactly
    let plain = grouped_schedule(false);
    assert_eq!(check_order(&plain, grouped_plan()), 0);
    assert_eq!(plain.drawn_ahead.left + plain.drawn_ahead.right, 0);
}

/// Every pair of windows of the two arms that overlap in time: their zones and times.
fn overlapping_windows(sched: &Schedule, mut each: impl FnMut(&Segment, &Zone, &Segment, &Zone)) {
    let tl = &sched.timeline;
    for a in &tl.arms.left.segments {
        for b in &tl.arms.right.segments {
            if a.t0_s >= b.t1_s() - 1e-9 || b.t0_s >= a.t1_s() - 1e-9 {
                continue;
            }
            for za in &a.zones {
                for zb in &b.zones {
                    let (a0, a1) = (a.t0_s + za.t0_s, a.t0_s + za.t1_s);
                    let (b0, b1) = (b.t0_s + zb.t0_s, b.t0_s + zb.t1_s);
                    if a0 < b1 - 1e-9 && b0 < a1 - 1e-9 {
                        each(a, za, b, zb);
                    }
                }
            }
        }
    }
}

#[test]
fn windows_of_the_two_arms_that_overlap_in_time_keep_the_clearance() {
    let sched = default_schedule();
    let need_m = 1e-3 * SchedParams::for_placement(placement()).clearance_mm;
    let mut pairs = 0;
    overlapping_windows(sched, |a, za, b, zb| {
        pairs += 1;
        assert!(
            za.clear_of(zb, need_m),
            "{:.0} mm apart: left {:?} at {:.2} s, right {:?} at {:.2} s",
            1e3 * za.gap(zb),
            a.activity,
            a.t0_s,
            b.activity,
            b.t0_s
        );
    });
    // the arms do work at the same time
    assert!(pairs > 0);
}

#[test]
fn shared_strokes_are_drawn_while_the_other_arm_stands_still() {
    let n = plan().strokes.len();
    let overrides = Overrides {
        shared: (0..n).map(|i| i % 2 == 0).collect(),
        ..Overrides::default()
    };
    let sched = scheduled(&overrides);
    let tl = &sched.timeline;
    let mut shared_drawn = 0;
    for side in Side::BOTH {
        for seg in &tl.arm(side).segments {
            let Activity::Stroke { stroke } = seg.activity else {
                continue;
            };
            assert_eq!(seg.shared, stroke % 2 == 0, "stroke {stroke}");
            assert_eq!(sched.assignments[stroke].shared, seg.shared);
            if !seg.shared {
                continue;
            }
            shared_drawn += 1;
            for o in &tl.arm(side.other()).segments {
                let overlap = o.t0_s < seg.t1_s() - 1e-9 && seg.t0_s < o.t1_s() - 1e-9;
                assert!(
                    !(overlap && o.moving()),
                    "{} arm {:?} at {:.2}..{:.2} s during shared stroke {stroke} at {:.2}..{:.2} s",
                    side.other(),
                    o.activity,
                    o.t0_s,
                    o.t1_s(),
                    seg.t0_s,
                    seg.t1_s()
                );
            }
        }
    }
    assert_eq!(shared_drawn, n.div_ceil(2));
}

#[test]
fn one_arm_alone_draws_everything_and_the_other_stays_parked() {
    let overrides = Overrides {
        only: Some(Side::Left),
        ..Overrides::default()
    };
    let sched = scheduled(&overrides);
    assert!(sched.assignments.iter().all(|a| a.side == Side::Left));
    let right = sched.timeline.arm(Side::Right);
    assert!(right.segments.iter().all(|s| !s.moving()));
    let strokes = sched.timeline.arm(Side::Left).segments.iter();
    let drawn = strokes.filter(|s| matches!(s.activity, Activity::Stroke { .. }));
    assert_eq!(drawn.count(), plan().strokes.len());
}

#[test]
fn an_empty_plan_and_parameters_out_of_range_are_refused() {
    let p = placement();
    let mut empty = plan().clone();
    empty.strokes.clear();
    let params = SchedParams::for_placement(p);
    let e = schedule(&empty, p, &params, &Overrides::default()).unwrap_err();
    assert!(matches!(e, SchedError::Plan { .. }), "{e}");
    for bad in [-1.0, f64::NAN, f64::INFINITY] {
        let params = SchedParams {
            clearance_mm: bad,
            ..SchedParams::for_placement(p)
        };
        let e = schedule(plan(), p, &params, &Overrides::default()).unwrap_err();
        assert!(
            matches!(
                e,
                SchedError::Param {
                    name: "clearance_mm",
                    ..
                }
            ),
            "{e}"
        );
    }
}

#[test]
fn keeping_the_paint_order_lays_no_stroke_over_one_it_covers_before_that_one_ended() {
    let p = placement();
    for (name, plan) in [("plain", plan()), ("grouped", grouped_plan())] {
        let params = SchedParams {
            keep_paint_order: true,
            ..SchedParams::for_placement(p)
        };
        let kept = schedule(plan, p, &params, &Overrides::default()).unwrap();
        let covers = predecessors(plan);
        let t = &kept.stroke_times_s;
        for (j, cs) in covers.iter().enumerate() {
            for &i in cs {
                assert!(
                    t[j].start_s >= t[i].end_s - 1e-9,
                    "{name}: stroke {j} at {:.2} s over {i}, which ends at {:.2} s",
                    t[j].start_s,
                    t[i].end_s
                );
            }
        }
        assert!(kept.paint_order.covered_pairs > 0, "{name}");
        assert_eq!(kept.paint_order.out_of_order, 0, "{name}");
        assert_eq!(kept.paint_order.pixels_changed, 0.0, "{name}");
        check_order(&kept, plan);
    }
    // the default lets the arms lay strokes over others out of order, and says so
    let fast = default_schedule();
    let covers = predecessors(plan());
    let t = &fast.stroke_times_s;
    let out: usize = covers
        .iter()
        .enumerate()
        .map(|(j, cs)| {
            cs.iter()
                .filter(|&&i| t[j].start_s < t[i].end_s - 1e-9)
                .count()
        })
        .sum();
    assert_eq!(fast.paint_order.out_of_order, out);
}
