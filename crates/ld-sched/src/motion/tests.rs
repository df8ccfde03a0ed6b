//! Tests of the motion check on whole runs: the exported programs of the fixture run pass,
//! programs written by the fixed-step waypoint rule fail (the break-check), and the figures.

use ld_kin::{PerArm, Side};

use super::*;
use crate::program::{ProgramParams, arm_program};
use crate::testing::{placement, scheduled};
use crate::urscript::tests::ID;
use crate::urscript::{SyncTarget, program_parts};

fn show(what: &str, m: &ArmMotion) {
    let f = |x: &Figures| {
        format!(
            "{} × med {:.3} p99 {:.3} max {:.3} ({:?})",
            x.count,
            x.median_mm,
            x.p99_mm,
            x.max_mm,
            x.worst.as_ref().map(|p| (&p.file, p.line))
        )
    };
    println!(
        "{what}: movej {}\n  blends {}\n  movel {}\n  movel blends {}\n  zone excess {:.3} mm (planned {:.3}, beyond {:.3}), overlaps {}, refused {:?}",
        f(&m.movej_chords),
        f(&m.movej_blends),
        f(&m.movel),
        f(&m.movel_blends),
        m.zone_excess_mm,
        m.planned_zone_excess_mm,
        m.zone_excess_beyond_plan_mm,
        m.overlaps,
        m.refused
    );
}

/// The fixture run's exported programs (scripts in parts of 150 moves, executor programs)
/// and the check's report on them, made once.
fn fixture_report() -> &'static (
    crate::urscript::ScriptParts,
    PerArm<crate::program::ArmProgram>,
    MotionReport,
) {
    static R: std::sync::OnceLock<(
        crate::urscript::ScriptParts,
        PerArm<crate::program::ArmProgram>,
        MotionReport,
    )> = std::sync::OnceLock::new();
    R.get_or_init(|| {
        let (pl, tl) = (placement(), &scheduled().schedule.timeline);
        let scripts = crate::urscript::program_parts_max(pl, tl, &SyncTarget::default(), ID, 150)
            .unwrap_or_else(|e| panic!("{e}"));
        let programs = PerArm::from_fn(|side| arm_program(pl, tl, side, &ProgramParams::default()));
        let report = check_exports(pl, tl, &scripts, &programs).unwrap_or_else(|e| panic!("{e}"));
        (scripts, programs, report)
    })
}

#[test]
fn the_exported_programs_stay_on_the_verified_run() {
    let (scripts, _, report) = fixture_report();
    assert!(report.refusal().is_none(), "{:?}", report.refusal());
    for side in Side::BOTH {
        assert!(scripts.arms[side].parts.len() > 1, "{side}: parts");
        for (what, m) in [
            ("scripts", &report.scripts[side]),
            ("executor", &report.executor[side]),
        ] {
            show(&format!("{side} {what}"), m);
            for f in [&m.movej_chords, &m.movej_blends, &m.movel, &m.movel_blends] {
                // the fixture's figures stay within 1 mm, well inside the limit
                assert!(
                    f.max_mm <= 1.0 && 1.0 < DEVIATION_LIMIT_MM,
                    "{side} {what}: {f:?}"
                );
            }
            assert!(
                m.movej_chords.count > 0 && m.movel.count > 0,
                "{side} {what}"
            );
            assert_eq!(m.overlaps, 0, "{side} {what}");
            assert!(m.zone_excess_beyond_plan_mm <= 1.0, "{side} {what}");
        }
        // the scripts' pen-up chords keep the Cartesian bound of their waypoints (their
        // blends add at most the blend bound)
        let m = &report.scripts[side];
        assert!(
            m.movej_chords.max_mm <= 0.5 + 0.05,
            "{side}: {:?}",
            m.movej_chords
        );
        assert!(m.movej_blends.count > 0, "{side}: pen-up moves blend");
    }
}

#[test]
fn the_fixed_step_rule_is_refused_on_the_fixture_too() {
    // the fixed-step rule's first moves after a segment's start blend 2 mm over 1 mm: the controller
    // would skip them (Overlapping Blends)
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let old = crate::urscript::fixed_step_programs(pl, tl, &SyncTarget::default(), ID);
    let p = script_path(
        pl,
        Side::Left,
        "left.script",
        &old[Side::Left],
        Some(tl.arm(Side::Left).q0),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let m = check_arm(pl, tl.arm(Side::Left), &[p]);
    assert!(m.overlaps > 0, "{m:?}");
    let e = m
        .refused
        .map(|r| r.error(Side::Left).to_string())
        .unwrap_or_default();
    assert!(e.contains("Overlapping Blends"), "{e}");
}

#[test]
fn rotation_vectors_stay_continuous_from_pose_to_pose() {
    let (scripts, programs, _) = fixture_report();
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let old = crate::urscript::fixed_step_programs(pl, tl, &SyncTarget::default(), ID);
    // the largest jump of the rotation vector between consecutive poses of a text's movel
    // and get_inverse_kin targets
    let largest_jump = |text: &str| -> f64 {
        let mut last: Option<[f64; 3]> = None;
        let mut worst: f64 = 0.0;
        for l in text.lines() {
            let Some(p) = l.split("p[").nth(1).and_then(|r| r.split(']').next()) else {
                continue;
            };
            if !(l.starts_with("  movel(") || l.contains("get_inverse_kin(")) {
                continue;
            }
            let v: Vec<f64> = p.split(',').filter_map(|x| x.trim().parse().ok()).collect();
            if v.len() != 6 {
                continue;
            }
            let r = [v[3], v[4], v[5]];
            if let Some(l) = last {
                worst = worst.max(
                    ((r[0] - l[0]).powi(2) + (r[1] - l[1]).powi(2) + (r[2] - l[2]).powi(2)).sqrt(),
                );
            }
            last = Some(r);
        }
        worst
    };
    let new_left: f64 = scripts
        .arms
        .left
        .parts
        .iter()
        .map(|p| largest_jump(&p.text))
        .fold(0.0, f64::max);
    let old_left = largest_jump(&old[Side::Left]);
    println!("largest rotation vector jump: {old_left:.3} rad before, {new_left:.3} after");
    // the left arm's pen points along a rotation of π: the vectors flipped before
    assert!(old_left > 5.0, "{old_left}");
    assert!(new_left < 0.5, "{new_left}");
    // the executor's poses too
    for side in Side::BOTH {
        let mut last: Option<[f64; 6]> = None;
        for step in &programs[side].steps {
            if let crate::program::Step::Movel { poses, .. } = step {
                for p in poses {
                    if let Some(l) = last {
                        let d = (3..6).map(|k| (p[k] - l[k]).powi(2)).sum::<f64>().sqrt();
                        assert!(d < 0.5, "{side}: {l:?} → {p:?}");
                    }
                    last = Some(*p);
                }
            }
        }
    }
}

/// The figures of the motion check on a plan of one's own, before (the programs of the
/// fixed-step rule, or a folder of scripts written by it: `LD_FIGURES_OLD`) and after:
/// `LD_FIGURES_PLAN=plan.mcap [LD_FIGURES_OLD=old-run/scripts] cargo test --release -p
/// ld-sched --lib -- --ignored motion_figures --nocapture`.
#[test]
#[ignore = "a measurement on a plan given in LD_FIGURES_PLAN"]
fn motion_figures() {
    let Ok(plan_path) = std::env::var("LD_FIGURES_PLAN") else {
        panic!("set LD_FIGURES_PLAN to a plan.mcap");
    };
    let plan = ld_core::plan_io::read_plan(std::path::Path::new(&plan_path))
        .unwrap_or_else(|e| panic!("{e}"));
    let pl = placement();
    let t = std::time::Instant::now();
    let run = crate::run::run(&plan, pl, &crate::run::RunParams::for_placement(pl))
        .unwrap_or_else(|e| panic!("{e}"));
    println!("scheduled in {:.1} s", t.elapsed().as_secs_f64());
    let tl = &run.schedule.timeline;
    let sync = SyncTarget::default();
    let t = std::time::Instant::now();
    let scripts = program_parts(pl, tl, &sync, ID);
    println!("scripts written in {:.1} s", t.elapsed().as_secs_f64());
    let programs = PerArm::from_fn(|side| arm_program(pl, tl, side, &ProgramParams::default()));
    let t = std::time::Instant::now();
    let after = check_exports(pl, tl, &scripts, &programs).unwrap_or_else(|e| panic!("{e}"));
    println!("checked in {:.1} s", t.elapsed().as_secs_f64());
    let old_dir = std::env::var("LD_FIGURES_OLD").ok();
    for side in Side::BOTH {
        let old: Vec<(String, String)> = match &old_dir {
            Some(dir) => {
                let mut files: Vec<_> = std::fs::read_dir(dir)
                    .unwrap_or_else(|e| panic!("{dir}: {e}"))
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.file_name()
                            .and_then(|n| n.to_str())
                            .is_some_and(|n| n.starts_with(side.name()) && n.ends_with(".script"))
                    })
                    .collect();
                files.sort();
                files
                    .iter()
                    .map(|p| {
                        let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("?");
                        (
                            name.to_owned(),
                            std::fs::read_to_string(p).unwrap_or_default(),
                        )
                    })
                    .collect()
            }
            None => vec![(
                format!("{side}.fixed_step.script"),
                crate::urscript::fixed_step_programs(pl, tl, &sync, ID)[side].clone(),
            )],
        };
        // the given parts start where the one before ended
        let mut paths = Vec::new();
        let mut start = Some(tl.arm(side).q0);
        for (name, text) in &old {
            let p = script_path(pl, side, name, text, start).unwrap_or_else(|e| panic!("{e}"));
            start = p.path.moves.last().map(|m| m.q);
            paths.push(p);
        }
        let before = check_arm(pl, tl.arm(side), &paths);
        let count = |texts: &mut dyn Iterator<Item = &str>| {
            let (mut bytes, mut movej, mut movel) = (0, 0, 0);
            for t in texts {
                bytes += t.len();
                movej += t.lines().filter(|l| l.starts_with("  movej(")).count();
                movel += t.lines().filter(|l| l.starts_with("  movel(")).count();
            }
            (bytes, movej, movel)
        };
        let b = count(&mut old.iter().map(|(_, t)| t.as_str()));
        let a = count(&mut scripts.arms[side].parts.iter().map(|p| p.text.as_str()));
        println!(
            "{side}: scripts {} parts, {} bytes, {} movej, {} movel before; {} parts, {} bytes, {} movej, {} movel after",
            old.len(),
            b.0,
            b.1,
            b.2,
            scripts.arms[side].parts.len(),
            a.0,
            a.1,
            a.2
        );
        show(&format!("{side} before"), &before);
        show(&format!("{side} after"), &after.scripts[side]);
        show(&format!("{side} executor"), &after.executor[side]);
        let json = serde_json::to_vec(&programs[side]).unwrap_or_default();
        println!("{side}: executor/{side}.json {} bytes", json.len());
    }
}

/// The corner case (`ld-cli plan --scene tests/corpus/files/good_scene.npz -n 200 -k 3`,
/// then `ld-cli run`): the right arm's segment whose pen-up `movej` chord at
/// `right.002.script` line 370 (the fixed-step rule) cut the corner where a Cartesian
/// line piece of a rack approach meets a joint piece. Written by [`write_corner_cut`].
const CORNER_CUT: &str = include_str!("testdata/corner_cut.json");

fn activity_of(name: &str) -> crate::timeline::Activity {
    use crate::timeline::{Activity, RackStep};
    match name {
        "rack_to_slot" => Activity::Rack {
            color: 0,
            step: RackStep::ToSlot,
        },
        "retreat" => Activity::Retreat,
        "home" => Activity::Home,
        _ => Activity::Travel { stroke: 0 },
    }
}

/// The corner case's segment as a one-segment timeline of the right arm (the left arm parked).
fn corner_cut() -> crate::timeline::Timeline {
    use ld_kin::{JointPath, Motion, PathSample, Phase, TimedPath};
    let v: serde_json::Value = serde_json::from_str(CORNER_CUT).unwrap_or_default();
    let f = |x: &serde_json::Value| x.as_f64().unwrap_or(f64::NAN);
    let joints = |x: &serde_json::Value| -> [f64; 6] { std::array::from_fn(|j| f(&x[j])) };
    let phases = [
        Phase::Travel,
        Phase::Descend,
        Phase::Approach,
        Phase::Draw,
        Phase::Lift,
    ];
    let samples: Vec<PathSample> = v["samples"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|s| PathSample {
                    q: joints(&s["q"]),
                    tip_world_m: [f(&s["tip"][0]), f(&s["tip"][1]), f(&s["tip"][2])],
                    phase: phases[s["phase"].as_u64().unwrap_or(0) as usize % 5],
                })
                .collect()
        })
        .unwrap_or_default();
    let list = |k: &str| -> Vec<f64> {
        v[k].as_array()
            .map(|a| a.iter().map(f).collect())
            .unwrap_or_default()
    };
    let q_start = joints(&v["q_start"]);
    let branch = ld_kin::Branch::ALL[v["branch"].as_u64().unwrap_or(0) as usize % 8];
    let timed = TimedPath {
        path: JointPath {
            side: Side::Right,
            motion: Motion::Travel,
            branch,
            samples,
        },
        times_s: list("times_s"),
        path_speed: list("path_speed"),
    };
    let seg = crate::timeline::Segment {
        t0_s: 0.0,
        duration_s: timed.duration_s(),
        activity: activity_of(v["activity"].as_str().unwrap_or("travel")),
        path: Some(timed),
        q_start,
        shared: false,
        clearance_mm: 38.0,
        zones: Vec::new(),
    };
    let pl = placement();
    let mut right = crate::timeline::ArmTimeline::new(Side::Right, q_start);
    right.segments.push(seg);
    let left = crate::timeline::ArmTimeline::new(Side::Left, pl.arm(Side::Left).home);
    crate::timeline::Timeline {
        arms: PerArm::new(left, right),
    }
}

/// The check of the right arm's program of a one-segment timeline, written by the
/// fixed-step rule and by the waypoints that ship (both shown).
fn right_arm_old_and_new(tl: &crate::timeline::Timeline) -> (ArmMotion, ArmMotion) {
    let pl = placement();
    let arm = tl.arm(Side::Right);
    let sync = SyncTarget::default();
    let check = |what: &str, text: &str| {
        let p = script_path(pl, Side::Right, "right.script", text, Some(arm.q0))
            .unwrap_or_else(|e| panic!("{e}"));
        let m = check_arm(pl, arm, &[p]);
        show(what, &m);
        m
    };
    (
        check(
            "fixed-step rule",
            &crate::urscript::fixed_step_programs(pl, tl, &sync, ID)[Side::Right],
        ),
        check(
            "the waypoints",
            &crate::urscript::programs(pl, tl, &sync, ID)[Side::Right],
        ),
    )
}

#[test]
fn the_fixed_step_corner_cut_is_refused_and_the_pen_up_waypoints_keep_it() {
    let tl = corner_cut();
    let arm = tl.arm(Side::Right);
    let q: Vec<[f64; 6]> = arm.segments[0]
        .path
        .as_ref()
        .map(|p| p.path.samples.iter().map(|s| s.q).collect())
        .unwrap_or_default();
    assert!(
        !crate::urscript::pen_up_corners(&q).is_empty(),
        "the segment has a line/joint corner"
    );
    // the fixed-step rule: the chord across the corner strays by 4.9 mm (6.95 mm in the
    // whole run, where a sync point inside the segment moves the waypoints after it)
    let (old, new) = right_arm_old_and_new(&tl);
    assert!(old.movej_chords.max_mm > 4.0, "{}", old.movej_chords.max_mm);
    let refused = old
        .refused
        .as_ref()
        .map(|r| r.error(Side::Right).to_string());
    assert!(
        refused
            .as_deref()
            .is_some_and(|e| e.starts_with("right arm, right.script line ")
                && e.contains("strays from the verified trajectory")),
        "{refused:?}"
    );
    // the pen-up waypoints keep the corner and every link within 0.5 mm
    assert!(new.refused.is_none(), "{:?}", new.refused);
    assert!(
        new.movej_chords.max_mm <= 0.5 + 0.05,
        "{}",
        new.movej_chords.max_mm
    );
    assert!(new.movej_blends.max_mm <= 1.0);
    assert_eq!(new.overlaps, 0);
}

/// Writes the corner case's segment ([`CORNER_CUT`]) from its run: `LD_FIGURES_PLAN` (the
/// 200-stroke plan.mcap), `LD_FIGURES_OLD` (its fixed-step `scripts/`), `LD_WRITE_CORNER` (the file).
#[test]
#[ignore = "writes a test fixture"]
fn write_corner_cut() {
    let (Ok(plan_path), Ok(old), Ok(out)) = (
        std::env::var("LD_FIGURES_PLAN"),
        std::env::var("LD_FIGURES_OLD"),
        std::env::var("LD_WRITE_CORNER"),
    ) else {
        panic!("set LD_FIGURES_PLAN, LD_FIGURES_OLD and LD_WRITE_CORNER");
    };
    let plan = ld_core::plan_io::read_plan(std::path::Path::new(&plan_path))
        .unwrap_or_else(|e| panic!("{e}"));
    let pl = placement();
    let run = crate::run::run(&plan, pl, &crate::run::RunParams::for_placement(pl))
        .unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(format!("{old}/right.002.script")).unwrap_or_default();
    let line = text.lines().nth(369).unwrap_or_default();
    let program = parse_script(
        "right.002.script",
        &format!("def x():\n  set_tcp(p[0, 0, 0, 0, 0, 0])\n{line}\nend\n"),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let Some(StatementKind::Movej {
        target: JointTarget::Joints(target),
        ..
    }) = program.statements.get(1).map(|s| s.kind)
    else {
        panic!("line 370 is not a movej: {line}");
    };
    let arm = run.schedule.timeline.arm(Side::Right);
    let seg = arm
        .segments
        .iter()
        .find(|s| {
            s.path.as_ref().is_some_and(|p| {
                p.path
                    .samples
                    .iter()
                    .any(|x| (0..6).all(|j| (x.q[j] - target[j]).abs() < 1e-5))
            })
        })
        .unwrap_or_else(|| panic!("no segment holds {target:?}"));
    let Some(tp) = &seg.path else { return };
    let phase = |p: ld_kin::Phase| match p {
        ld_kin::Phase::Travel => 0,
        ld_kin::Phase::Descend => 1,
        ld_kin::Phase::Approach => 2,
        ld_kin::Phase::Draw => 3,
        ld_kin::Phase::Lift => 4,
    };
    let samples: Vec<serde_json::Value> = tp
        .path
        .samples
        .iter()
        .map(|s| serde_json::json!({"q": s.q, "tip": s.tip_world_m, "phase": phase(s.phase)}))
        .collect();
    let json = serde_json::json!({
        "about": "the right arm's segment of the 200-stroke run whose movej chord at right.002.script line 370 cut a line/joint corner",
        "activity": crate::program::activity_name(&seg.activity),
        "q_start": seg.q_start,
        "branch": tp.path.branch.index(),
        "samples": samples,
        "times_s": tp.times_s,
        "path_speed": tp.path_speed,
    });
    std::fs::write(&out, serde_json::to_string(&json).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{out}: {e}"));
}

/// A drawing stroke of the right arm with spikes: samples 8 mm apart along a line, each
/// followed by one 1.97 mm off it (0.3 mm along) from a drawing state of the fixture run, as a one-segment timeline (the left arm
/// parked).
fn spiked_stroke() -> crate::timeline::Timeline {
    use crate::timeline::{Activity, ArmTimeline, Segment, Timeline};
    use ld_kin::{JointPath, Motion, PathSample, Phase, TimedPath};
    let pl = placement();
    let side = Side::Right;
    let q0 = scheduled()
        .schedule
        .timeline
        .arm(side)
        .segments
        .iter()
        .filter_map(|s| s.path.as_ref())
        .flat_map(|p| p.path.samples.iter())
        .find(|s| s.phase == Phase::Draw)
        .map(|s| s.q)
        .unwrap_or_else(|| panic!("the fixture draws"));
    let kin = ControllerKin::with_pen(pl, side);
    let arm = pl.arm(side);
    let p0 = kin.tcp_pose(&q0);
    let mut near = q0;
    let samples: Vec<PathSample> = (0..=8)
        .map(|k| {
            let (x, y) = if k % 2 == 1 {
                (f64::from(k / 2) * 8.0 + 0.3, 1.95)
            } else {
                (f64::from(k / 2) * 8.0, 0.0)
            };
            let p = nalgebra::Translation3::new(x * 1e-3, y * 1e-3, 0.0) * p0;
            near = kin
                .ik_near(&p, &near)
                .unwrap_or_else(|| panic!("no IK at sample {k}"));
            let tip = arm.model.tool0_pose_chain(&near) * arm.tool0_from_tip;
            PathSample {
                q: near,
                // the root frame: distances along the path as in the world
                tip_world_m: tip.translation.vector.into(),
                phase: Phase::Draw,
            }
        })
        .collect();
    let n = samples.len();
    let timed = TimedPath {
        path: JointPath {
            side,
            motion: Motion::Stroke(0),
            branch: ld_kin::Branch::ALL[0],
            samples,
        },
        times_s: (0..n).map(|k| k as f64 * 0.05).collect(),
        path_speed: vec![0.01; n],
    };
    let seg = Segment {
        t0_s: 0.0,
        duration_s: timed.duration_s(),
        activity: Activity::Stroke { stroke: 0 },
        path: Some(timed),
        q_start: q0,
        shared: false,
        clearance_mm: 38.0,
        zones: Vec::new(),
    };
    let mut right = ArmTimeline::new(side, q0);
    right.segments.push(seg);
    let left = ArmTimeline::new(Side::Left, pl.arm(Side::Left).home);
    Timeline {
        arms: PerArm::new(left, right),
    }
}

#[test]
fn pen_down_waypoints_keep_the_spikes_that_the_2_mm_rule_cuts() {
    // a waypoint at the first sample 2 mm or more from the last lands on every other one:
    // the chords skip the spikes and pass 1.5 mm from the path, past the pen-down limit
    let (old, new) = right_arm_old_and_new(&spiked_stroke());
    assert!(old.movel.max_mm > PEN_DOWN_LIMIT_MM, "{:?}", old.movel);
    let refused = old
        .refused
        .as_ref()
        .map(|r| r.error(Side::Right).to_string())
        .unwrap_or_default();
    assert!(
        refused.starts_with("right arm, right.script line ")
            && refused.contains("movel")
            && refused.contains("at most 1.00 mm"),
        "{refused}"
    );
    // the pen-down waypoints keep every spike
    assert!(new.refused.is_none(), "{:?}", new.refused);
    assert!(new.movel.max_mm <= 0.5 + 0.05, "{:?}", new.movel);
    assert!(
        new.movel_blends.max_mm <= PEN_DOWN_LIMIT_MM,
        "{:?}",
        new.movel_blends
    );
}
