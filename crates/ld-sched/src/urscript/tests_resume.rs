//! Tests of the resume inside a part: the recovery program retraces the window's controller
//! path back to its start (within 1 mm, no overlapping blends, the gripper as it was there),
//! the resume part stays on the verified trajectory, at random stop points of real parts, in
//! the first window, at a sync point, and an arm moved off its path is refused.

use ld_kin::{JOINTS, Joints, Side};
use proptest::prelude::*;

use super::body;
use super::check;
use super::parts::program_parts_with;
use super::resume::{locate, window_of};
use super::tests::ID;
use super::*;
use crate::error::SchedError;
use crate::motion::{StatementKind, check_arm, parse_script, retrace_deviation_m, script_path};
use crate::testing::{placement, scheduled};

/// Both arms' parts of the fixture run, cut small (several parts each).
fn parts() -> &'static ScriptParts {
    static P: std::sync::OnceLock<ScriptParts> = std::sync::OnceLock::new();
    P.get_or_init(|| {
        program_parts_with(
            placement(),
            &scheduled().schedule.timeline,
            &SyncTarget::default(),
            ID,
            150,
        )
    })
}

fn max_abs(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

/// The gripper states the statements of `text` set, in order.
fn grippers(text: &str) -> Vec<bool> {
    parse_script("x", text)
        .unwrap_or_else(|e| panic!("{e}"))
        .statements
        .iter()
        .filter_map(|s| match s.kind {
            StatementKind::Gripper { closed } => Some(closed),
            _ => None,
        })
        .collect()
}

/// Resumes `part` of `side` after `window` with the arm at `actual` and checks both programs
/// with the motion model; returns the resume and the largest deviation (mm) of the recovery.
fn checked(side: Side, part: &Part, window: usize, actual: Joints) -> (Resume, f64) {
    let pl = placement();
    let r = resume(pl, &part.text, window, actual).unwrap_or_else(|e| panic!("{e}"));
    let win = window_of(pl, &part.text, window).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(r.start_q, win.start_q());
    for text in [&r.recovery, &r.text] {
        check::check(text).unwrap_or_else(|e| panic!("{e}\n{text}"));
    }
    // the recovery: from where the arm stands, back along the window's path to its start
    let rec =
        script_path(pl, side, "recovery", &r.recovery, None).unwrap_or_else(|e| panic!("{e}"));
    assert!(max_abs(&rec.path.start, &actual) < 1e-6);
    assert!(
        rec.path.overlaps.is_empty(),
        "overlapping blends {:?}",
        rec.path.overlaps
    );
    let end = rec
        .path
        .pieces
        .last()
        .and_then(|p| p.q.last())
        .copied()
        .unwrap_or(rec.path.start);
    assert!(
        max_abs(&end, &r.start_q) < 1e-6,
        "ends {end:?}, not {:?}",
        r.start_q
    );
    let mut along = vec![win.path.start];
    along.extend(win.path.pieces.iter().flat_map(|p| p.q.iter().copied()));
    let dev_mm = retrace_deviation_m(pl, side, &along, &rec.path) * 1e3;
    assert!(
        dev_mm <= 1.0,
        "the recovery strays {dev_mm:.3} mm from the path it retraces"
    );
    // the gripper: the recovery leaves it as the resume part sets it at the window's start
    let (rec_g, res_g, part_g) = (
        grippers(&r.recovery),
        grippers(&r.text),
        grippers(&part.text),
    );
    if r.text != part.text {
        let after: Vec<&str> = r
            .text
            .lines()
            .skip_while(|l| !l.starts_with("  # resumes part"))
            .collect();
        let first = grippers(&format!("def x():\n{}\n", after.join("\n")));
        assert_eq!(
            rec_g.last(),
            first.first(),
            "{side} part {} window {window}",
            part.number
        );
    } else {
        assert_eq!(rec_g.last(), part_g.first());
    }
    assert!(!res_g.is_empty());
    // the resume part: on the verified trajectory, its statements from the sync point on the
    // part's own
    let p = script_path(pl, side, &part.file, &r.text, None).unwrap_or_else(|e| panic!("{e}"));
    let tl = &scheduled().schedule.timeline;
    let m = check_arm(pl, tl.arm(side), &[p]);
    assert!(m.refused.is_none(), "{:?}", m.refused);
    for f in [&m.movej_chords, &m.movej_blends, &m.movel, &m.movel_blends] {
        assert!(f.max_mm <= 1.0, "{f:?}");
    }
    let kinds = |t: &str| -> Vec<StatementKind> {
        let p = parse_script("x", t).unwrap_or_else(|e| panic!("{e}"));
        p.statements
            .iter()
            .filter(|s| s.kind.is_motion() || matches!(s.kind, StatementKind::Sync { .. }))
            .map(|s| s.kind)
            .collect()
    };
    let (mine, own) = (kinds(&r.text), kinds(&part.text));
    assert!(
        own.ends_with(&mine),
        "the resume part is not the part's tail"
    );
    let expect_entry = format!("  LD_ENTRY = {window}\n");
    assert!(r.text.contains(&expect_entry));
    assert!(
        r.text
            .contains(&format!("  ld_at({})", body::joints_str(&r.start_q)))
    );
    (r, dev_mm)
}

/// The counts an arm can stop a part with: its entry and every count it reports
/// (`ld_sync`).
fn windows_of(part: &Part) -> Vec<usize> {
    let p = parse_script("x", &part.text).unwrap_or_else(|e| panic!("{e}"));
    let mut out = vec![part.entry];
    out.extend(p.statements.iter().filter_map(|s| match s.kind {
        StatementKind::Sync { window, .. } => Some(window),
        _ => None,
    }));
    out.dedup();
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]
    #[test]
    fn a_stop_anywhere_in_a_window_goes_back_along_its_path_and_resumes_on_the_verified_run(
        right in prop::bool::ANY,
        part_pick in 0.0f64..1.0,
        window_pick in 0.0f64..1.0,
        point_pick in 0.0f64..1.0,
        offset in prop::array::uniform6(-2e-4f64..2e-4),
    ) {
        let side = if right { Side::Right } else { Side::Left };
        let parts = &parts().arms[side].parts;
        let part = &parts[((part_pick * parts.len() as f64) as usize).min(parts.len() - 1)];
        let ws = windows_of(part);
        let w = ws[((window_pick * ws.len() as f64) as usize).min(ws.len() - 1)];
        let win = window_of(placement(), &part.text, w).unwrap_or_else(|e| panic!("{e}"));
        let states: Vec<Joints> = win.path.pieces.iter().flat_map(|p| p.q.iter().copied()).collect();
        let at = if states.is_empty() {
            win.path.start
        } else {
            states[((point_pick * states.len() as f64) as usize).min(states.len() - 1)]
        };
        let actual: Joints = std::array::from_fn(|j| at[j] + offset[j]);
        let (r, _) = checked(side, part, w, actual);
        prop_assert!(r.distance_rad <= 2e-4 + 1e-12);
    }
}

#[test]
fn a_stop_in_the_first_window_resumes_with_the_first_part_itself() {
    let part = &parts().arms[Side::Left].parts[0];
    let win = window_of(placement(), &part.text, 0).unwrap_or_else(|e| panic!("{e}"));
    let states: Vec<Joints> = win
        .path
        .pieces
        .iter()
        .flat_map(|p| p.q.iter().copied())
        .collect();
    assert!(states.len() > 10);
    let (r, dev) = checked(Side::Left, part, 0, states[states.len() * 2 / 3]);
    assert_eq!(r.text, part.text);
    assert!(max_abs(&r.start_q, &part.start_q) < 1e-6);
    assert!(r.recovery.contains("movej(") || r.recovery.contains("movel("));
    eprintln!("window 0: the recovery within {dev:.3} mm of its path");
}

#[test]
fn a_stop_at_a_sync_point_moves_nowhere_and_resumes_there() {
    let part = &parts().arms[Side::Right].parts[1];
    let w = windows_of(part)[1];
    let win = window_of(placement(), &part.text, w).unwrap_or_else(|e| panic!("{e}"));
    let (r, _) = checked(Side::Right, part, w, win.start_q());
    assert!(
        !r.recovery.contains("movej(") && !r.recovery.contains("movel("),
        "{}",
        r.recovery
    );
    assert_ne!(r.text, part.text);
}

#[test]
fn a_pen_handled_in_the_window_is_handled_back_in_the_recovery() {
    // a window whose gripper changes inside it, the arm stopped at its end
    let mut found = 0;
    for side in Side::BOTH {
        for part in &parts().arms[side].parts {
            for w in windows_of(part) {
                let Ok(win) = window_of(placement(), &part.text, w) else {
                    continue;
                };
                let Some(end) = win.path.pieces.last().and_then(|p| p.q.last()).copied() else {
                    continue;
                };
                let gs = grippers(&part.text);
                let inside = parse_script("x", &part.text)
                    .unwrap_or_else(|e| panic!("{e}"))
                    .statements
                    .iter()
                    .filter(|s| {
                        s.line > win.sync_line.unwrap_or(usize::MAX) && s.line < win.end_line
                    })
                    .any(|s| matches!(s.kind, StatementKind::Gripper { .. }));
                if !inside || gs.len() < 2 {
                    continue;
                }
                let (r, _) = checked(side, part, w, end);
                let rec = grippers(&r.recovery);
                assert!(rec.len() >= 2, "{side} {w}: {rec:?}\n{}", r.recovery);
                assert!(r.recovery.contains("again"), "{}", r.recovery);
                found += 1;
            }
        }
    }
    assert!(found > 0, "no window handles a pen inside it");
}

#[test]
fn an_arm_moved_off_its_path_is_refused_naming_arm_part_window_and_distance() {
    let part = &parts().arms[Side::Left].parts[1];
    let w = windows_of(part)[1];
    let win = window_of(placement(), &part.text, w).unwrap_or_else(|e| panic!("{e}"));
    let mut q = win.start_q();
    // within the tolerance: resumed
    q[0] += 0.015;
    let on = locate(&win.path, &q);
    assert!(on.distance_rad <= OFF_PATH_RAD);
    assert!(resume(placement(), &part.text, w, q).is_ok());
    // jogged away: refused
    q[1] += 0.3;
    q[0] += 0.3;
    match resume(placement(), &part.text, w, q) {
        Err(e @ SchedError::OffPath { .. }) => {
            let msg = e.to_string();
            for needle in [
                "the left arm was moved off its path".to_owned(),
                format!("part {}'s", part.number),
                format!("after window {w}"),
                "rad from every point".to_owned(),
                "jog it back".to_owned(),
            ] {
                assert!(msg.contains(&needle), "{needle:?} not in {msg}");
            }
            assert!(!msg.contains('\n'));
        }
        other => panic!("not refused: {other:?}"),
    }
    // a window the part does not hold
    let e = resume(placement(), &part.text, part.done_at_end + 5, win.start_q());
    assert!(matches!(e, Err(SchedError::Script { .. })), "{e:?}");
}
