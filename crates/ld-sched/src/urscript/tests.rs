//! Tests of the whole programs: the ids and the plan hash they carry, their grammar, the
//! moves through the controller's inverse kinematics, the blends before sync points and the
//! straight descents and lifts as one move each; and the fixtures the parts' tests share ([`both`], [`ID`]).

use ld_kin::{JOINTS, PerArm, Phase, Pose, Side};

use super::check;
use super::straight::{Stmt, stop_at_syncs};
use super::*;
use crate::handshake::SyncPoint;
use crate::moves::GRIP_S;
use crate::testing::placement;
pub(super) use crate::testing::scheduled;
use crate::timeline::{Activity, RackStep};

pub(crate) const ID: RunId = RunId::from_u128(0x0123_4567_89ab_cdef_0011_2233_4455_6677);

pub(super) fn both(sync: &SyncTarget, id: RunId) -> PerArm<String> {
    programs(placement(), &scheduled().schedule.timeline, sync, id)
}

/// The value of `NAME = ...` in a program.
pub(super) fn var<'a>(text: &'a str, name: &str) -> Option<&'a str> {
    let prefix = format!("  {name} = ");
    text.lines()
        .find_map(|l| l.strip_prefix(prefix.as_str()))
        .map(|v| v.trim_matches('"'))
}

#[test]
fn both_programs_carry_one_run_id_and_plan_hash() {
    let sync = SyncTarget::default();
    let p = both(&sync, ID);
    let hash = var(&p[Side::Left], "LD_PLAN_HASH").unwrap_or_default();
    assert_eq!(hash.len(), 16, "{hash}");
    assert!(hash.bytes().all(|b| b.is_ascii_hexdigit()));
    for side in Side::BOTH {
        let text = &p[side];
        assert_eq!(var(text, "LD_ARM"), Some(side.name()));
        assert_eq!(
            var(text, "LD_RUN_ID"),
            Some("0123456789abcdef0011223344556677")
        );
        assert_eq!(var(text, "LD_PLAN_HASH"), Some(hash));
        assert_eq!(var(text, "LD_SYNC_HOST"), Some("192.168.1.100"));
        assert_eq!(var(text, "LD_SYNC_PORT"), Some("30100"));
        // the hello, then the position check, then the link thread started and linked,
        // all before any motion
        let hello = text
            .find("  ld_send(str_cat(\"hello \"")
            .unwrap_or(usize::MAX);
        let at = text.find("\n  ld_at([").unwrap_or(usize::MAX);
        let link = text.find("ld_link_thread = run ld_link()").unwrap_or(0);
        let linked = text.find("  while not ld_linked:").unwrap_or(0);
        let first_move = text.find("  movej(").unwrap_or(0);
        assert!(
            hello < at && at < link && link < linked && linked < first_move,
            "{side}"
        );
        assert!(text.contains("to_str(LD_PART), str_cat(\" \", to_str(LD_ENTRY))"));
        assert_eq!(var(text, "LD_PART"), Some("1"));
        assert_eq!(var(text, "LD_ENTRY"), Some("0"));
        assert_eq!(var(text, "LD_PROTOCOL"), Some("2"));
        // the end: bye, the link thread stopped, both connections closed
        let tail: Vec<&str> = text.lines().rev().take(5).collect();
        assert_eq!(
            tail,
            [
                "end",
                "  socket_close(\"ld\")",
                "  socket_close(\"ld_link\")",
                "  kill ld_link_thread",
                "  ld_send(\"bye\")",
            ]
        );
        // a fault answer (-1) latches, and every sync point halts on it
        assert!(text.contains("        if r[1] < 0:\n          ld_fault = True"));
        // the link thread: its own connection, every beat answered or counted against the
        // 2 s watchdog, its time slice given up on every pass
        let link = text.split("  thread ld_link():").nth(1).unwrap_or_default();
        let link = link.split("\n  end\n").next().unwrap_or_default();
        for needle in [
            "socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld_link\")",
            "      if not socket_send_line(\"beat\", \"ld_link\"):",
            "      r = socket_read_ascii_float(1, \"ld_link\", 0.5)",
            "          sleep(0.05)",
            "          sleep(0.5)",
            "        quiet = quiet + 0.5\n        if quiet >= 2:",
            "no answer from the handshake coordinator for 2 s",
            "\n        sync()",
        ] {
            assert!(link.contains(needle), "{needle:?} not in {link}");
        }
        assert!(
            !link.contains("\"ld\")"),
            "the thread uses the sync channel"
        );
        let main_lines = text.split("  thread ld_link():").collect::<Vec<_>>();
        let after = main_lines
            .get(1)
            .map_or("", |t| t.split_once("\n  end\n").map_or("", |x| x.1));
        let before_kill = after
            .split("  kill ld_link_thread")
            .next()
            .unwrap_or_default();
        assert!(
            !before_kill.contains("ld_link\""),
            "the main program uses the link channel while the thread runs"
        );
        // every send on the sync channel is checked
        assert_eq!(
            text.matches("socket_send_line(").count(),
            text.matches("if not socket_send_line(").count(),
            "{side}"
        );
        assert!(text.contains("    while ld_fault or ld_other < need:\n      if ld_fault:"));
        // the only open-loop waits are the gripper's, each right after it is switched
        // (and the payload set), as long as the schedule holds the arm in the slot
        let lines: Vec<&str> = text.lines().collect();
        let mut sleeps = 0;
        for (k, l) in lines
            .iter()
            .enumerate()
            .filter(|(_, l)| l.starts_with("  sleep("))
        {
            assert!(
                l.starts_with(&format!("  sleep({GRIP_S})  # the gripper")),
                "{l}"
            );
            assert!(k >= 2 && lines[k - 2].starts_with("  set_tool_digital_out(0, "));
            sleeps += 1;
        }
        let switched = lines
            .iter()
            .filter(|l| l.starts_with("  set_tool_digital_out(0, "))
            .count();
        assert_eq!(sleeps + 1, switched, "{side}: one at the start has no wait");
    }
    assert_eq!(
        program(
            placement(),
            &scheduled().schedule.timeline,
            Side::Right,
            &sync,
            ID
        ),
        p[Side::Right]
    );
}

#[test]
fn the_plan_hash_follows_the_motion_only() {
    let sync = SyncTarget::default();
    let hash = |p: &PerArm<String>| var(&p[Side::Left], "LD_PLAN_HASH").map(str::to_owned);
    let a = both(&sync, ID);
    assert_eq!(hash(&a), hash(&both(&sync, ID)), "deterministic");
    let other = SyncTarget::parse("10.0.0.9:4000").unwrap_or_default();
    let b = both(&other, RunId::from_u128(7));
    assert_eq!(
        hash(&a),
        hash(&b),
        "the address and the run id are not the plan"
    );
    assert_ne!(a[Side::Left], b[Side::Left]);
    // one joint of one waypoint (a motion's end: always one) moved by 1 mrad: another plan
    let mut timeline = scheduled().schedule.timeline.clone();
    let moved = timeline
        .arms
        .right
        .segments
        .iter_mut()
        .filter_map(|s| s.path.as_mut())
        .find_map(|tp| tp.path.samples.last_mut());
    match moved {
        Some(smp) => smp.q[0] += 1e-3,
        None => panic!("no motion in the right arm's timeline"),
    }
    let c = programs(placement(), &timeline, &sync, ID);
    assert_ne!(hash(&a), hash(&c));
    assert_eq!(
        hash(&c),
        var(&c[Side::Right], "LD_PLAN_HASH").map(str::to_owned)
    );
}

#[test]
fn run_ids_are_random_and_read_back() {
    let (a, b) = (RunId::random(), RunId::random());
    assert_ne!(a, b);
    for id in [a, b, ID, RunId::from_u128(0)] {
        let text = id.to_string();
        assert_eq!(text.len(), 32, "{text}");
        assert_eq!(text.parse::<RunId>(), Ok(id));
    }
    assert_eq!("0123456789ABCDEF0011223344556677".parse::<RunId>(), Ok(ID));
    for bad in [
        "",
        "0123",
        "0123456789abcdef00112233445566778",
        "+123456789abcdef0011223344556677",
        "0123456789abcdeg0011223344556677",
    ] {
        assert!(bad.parse::<RunId>().is_err(), "{bad:?}");
    }
}

#[test]
fn blocks_balance() {
    let p = both(&SyncTarget::default(), ID);
    for side in Side::BOTH {
        let text = &p[side];
        let mut depth = 0_i64;
        let mut defs = 0;
        for line in text.lines().map(str::trim) {
            let opens = ["def ", "thread ", "if ", "while "]
                .iter()
                .any(|k| line.starts_with(k))
                && line.ends_with(':');
            if opens {
                depth += 1;
                defs += usize::from(line.starts_with("def "));
            } else if line == "end" {
                depth -= 1;
            }
            assert!(depth >= 0, "{side}: unbalanced at {line:?}");
        }
        assert_eq!(depth, 0, "{side}");
        assert_eq!(
            defs, 6,
            "the program, ld_halt, ld_send, ld_sync, ld_joint_at and ld_at"
        );
    }
}

/// The statements of a program's body, comments and blank lines left out.
pub(super) fn statements(text: &str) -> impl Iterator<Item = &str> {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
}

/// The blend radius of a motion statement (0 without one).
pub(super) fn blend(stmt: &str) -> Option<f64> {
    if !(stmt.starts_with("movel(") || stmt.starts_with("movej(")) {
        return None;
    }
    let code = stmt.split('#').next().unwrap_or_default();
    Some(
        code.split("r=")
            .nth(1)
            .and_then(|r| r.trim_end().trim_end_matches(')').parse().ok())
            .unwrap_or(0.0),
    )
}

#[test]
fn the_scripts_pass_the_grammar_check() {
    let p = both(&SyncTarget::default(), ID);
    let own = [
        "ld_halt",
        "ld_send",
        "ld_sync",
        "ld_link",
        "ld_joint_at",
        "ld_at",
    ];
    for side in Side::BOTH {
        let stats = check::check(&p[side]).unwrap_or_else(|e| panic!("{side}: {e}"));
        assert!(stats.movel > 0 && stats.movej > 0, "{side}: {stats:?}");
        assert_eq!(stats.motions, stats.movel + stats.movej);
        assert!(stats.syncs > 0, "{side}: the 2-arm run has sync points");
        for f in &stats.called {
            assert!(
                check::BUILTINS.contains(&f.as_str()) || own.contains(&f.as_str()),
                "{side}: {f}"
            );
        }
        // the same program cut short, or calling a function of nobody's, is refused
        let unbalanced = p[side].replacen("    end\n  end\n", "    end\n", 1);
        assert!(check::check(&unbalanced).is_err(), "{side}");
        let unknown = p[side].replacen("  set_tcp(", "  set_tcp_pose(", 1);
        assert!(check::check(&unknown).is_err(), "{side}");
    }
}

#[test]
fn moves_to_a_slot_or_a_stroke_start_go_through_the_controllers_inverse_kinematics() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let p = programs(pl, tl, &SyncTarget::default(), ID);
    for side in Side::BOTH {
        let arm = tl.arm(side);
        let want = arm
            .segments
            .iter()
            .filter(|s| {
                // a move of no duration (an arm already there) writes no statement
                s.moving()
                    && s.t1_s() > s.t0_s
                    && matches!(
                        s.activity,
                        Activity::Travel { .. }
                            | Activity::Rack {
                                step: RackStep::ToSlot,
                                ..
                            }
                    )
            })
            .count();
        let calls: Vec<&str> = p[side]
            .lines()
            .filter(|l| l.contains("get_inverse_kin("))
            .collect();
        assert_eq!(calls.len(), want, "{side}");
        assert!(want > 2, "{side}");
        // the pose is our forward kinematics of the joints given as qnear, and the move
        // stops there (the next move starts from the controller's pose)
        let pa = pl.arm(side);
        let dh0_from_root = pa.model.geometry().root_from_dh0.inverse();
        for l in &calls {
            assert!(
                l.starts_with("  movej(get_inverse_kin(p[") && l.ends_with("r=0.000000)"),
                "{l}"
            );
            let nums = |s: &str| -> Vec<f64> {
                s.split(',').filter_map(|x| x.trim().parse().ok()).collect()
            };
            let pose = l.split("p[").nth(1).and_then(|x| x.split(']').next());
            let q = l.split("qnear=[").nth(1).and_then(|x| x.split(']').next());
            let (pose, q) = (nums(pose.unwrap_or("")), nums(q.unwrap_or("")));
            assert_eq!((pose.len(), q.len()), (6, 6), "{l}");
            let mut qj = [0.0; JOINTS];
            qj.copy_from_slice(&q);
            let tip = dh0_from_root * pa.model.tool0_pose_chain(&qj) * pa.tool0_from_tip;
            let t = tip.translation.vector;
            let d = ((t.x - pose[0]).powi(2) + (t.y - pose[1]).powi(2) + (t.z - pose[2]).powi(2))
                .sqrt();
            assert!(d < 1e-5, "{side}: {d} m off: {l}");
        }
        let stats = check::check(&p[side]).unwrap_or_else(|e| panic!("{side}: {e}"));
        assert!(stats.called.contains("get_inverse_kin"));
    }
}

#[test]
fn moves_before_sync_points_stop_and_others_blend() {
    let p = both(&SyncTarget::default(), ID);
    for side in Side::BOTH {
        let (mut syncs, mut blended) = (0, 0);
        let mut last_blend = None;
        for stmt in statements(&p[side]) {
            if let Some(r) = blend(stmt) {
                blended += usize::from(r > 0.0);
                last_blend = Some(r);
            } else if stmt.starts_with("ld_sync(") && last_blend.is_some() {
                syncs += 1;
                assert_eq!(
                    last_blend,
                    Some(0.0),
                    "{side}: a blended move before {stmt}"
                );
            }
        }
        assert!(
            syncs > 0 && blended > 0,
            "{side}: {syncs} sync points, {blended} blends"
        );
    }
}

#[test]
fn straight_descents_and_lifts_are_one_move_each() {
    let (p, tl) = (placement(), &scheduled().schedule.timeline);
    let sync = SyncTarget::default();
    let after = programs(p, tl, &sync, ID);
    for side in Side::BOTH {
        let a = check::check(&after[side]).map(|s| s.motions).unwrap_or(0);
        assert!(a > 0, "{side}");
        // per stroke: one descent, one approach and one lift (travel and approach speed
        // movels), each cut once more at most by every sync point inside the stroke
        let limits = p.timing_limits(side);
        let travel = format!("v={:.4}", limits.tip_speed_m_s(Phase::Lift));
        let approach = format!("v={:.4}", limits.tip_speed_m_s(Phase::Approach));
        let over = |text: &str| {
            let mut strokes = 0;
            let mut over = 0;
            for seg in text.split("  # t = ").skip(1) {
                if !seg.contains("Stroke {") {
                    continue;
                }
                strokes += 1;
                let n = |v: &str| {
                    seg.lines()
                        .filter(|l| l.starts_with("  movel(") && l.contains(v))
                        .count()
                };
                let syncs = seg.matches("ld_sync(").count();
                over += usize::from(n(&travel) + n(&approach) > 3 + syncs);
            }
            (strokes, over)
        };
        let (strokes, over_after) = over(&after[side]);
        assert!(strokes > 0, "{side}");
        assert_eq!(
            over_after, 0,
            "{side}: strokes with descents or lifts in pieces"
        );
    }
}

/// The motion statements of a program (trimmed), comments dropped.
pub(super) fn motions(text: &str) -> Vec<&str> {
    statements(text)
        .filter(|l| l.starts_with("movel(") || l.starts_with("movej("))
        .map(|l| l.split('#').next().unwrap_or_default().trim())
        .collect()
}

pub(super) fn sync_lines(text: &str) -> Vec<&str> {
    statements(text)
        .filter(|l| l.starts_with("ld_sync("))
        .collect()
}

/// The six numbers of `movej([..], ..)` or `movel(p[..], ..)`.
pub(super) fn target(stmt: &str) -> [f64; 6] {
    let inner = stmt
        .split('[')
        .nth(1)
        .and_then(|t| t.split(']').next())
        .unwrap_or_default();
    let v: Vec<f64> = inner
        .split(',')
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    std::array::from_fn(|k| v.get(k).copied().unwrap_or(f64::NAN))
}

fn piece(z_mm: f64, x_mm: f64, phase: Phase, v: f64) -> Stmt {
    Stmt::Linear {
        pose: Pose::translation(x_mm * 1e-3, 0.0, z_mm * 1e-3),
        q: [0.0; JOINTS],
        phase,
        v,
        r: 0.0005,
    }
}

#[test]
fn the_move_before_a_sync_point_stops_there() {
    let down = |z: f64| piece(z, 0.0, Phase::Descend, 0.15);
    let sp = SyncPoint {
        window: 1,
        segment: 0,
        zone: 1,
        need: 0,
        report: true,
    };
    let mut stmts = vec![
        down(18.0),
        down(16.0),
        Stmt::Sync(sp),
        down(12.0),
        piece(0.0, 1.0, Phase::Draw, 0.04),
    ];
    stop_at_syncs(&mut stmts);
    let blends: Vec<Option<f64>> = stmts
        .iter_mut()
        .map(|s| s.blend_mut().map(|r| *r))
        .collect();
    assert_eq!(
        blends,
        [Some(0.0005), Some(0.0), None, Some(0.0005), Some(0.0005)]
    );
}

proptest::proptest! {
    /// Two neighbouring blends as the text writes them never overlap, however short the move
    /// between them (a radius rounded up to 0.1 mm would: 0.36 mm of a 0.8 mm move read 0.4).
    #[test]
    fn written_blend_radii_of_neighbours_never_overlap(
        lens_mm in proptest::collection::vec(0.01f64..5.0, 3),
        want_mm in 0.1f64..3.0,
    ) {
        let [a, b, c] = [lens_mm[0] * 1e-3, lens_mm[1] * 1e-3, lens_mm[2] * 1e-3];
        let read = |r: f64| body::blend_str(r).parse::<f64>().unwrap_or(f64::NAN);
        let r_in = read(crate::motion::blend_radius(want_mm * 1e-3, a, b));
        let r_out = read(crate::motion::blend_radius(want_mm * 1e-3, b, c));
        proptest::prop_assert!(r_in + r_out <= b, "{r_in} + {r_out} > {b}");
    }
}
