//! Tests of the parts: the payload each part starts with, part sizes in and out of range,
//! parts that continue where the one before ended, and the manifest.

use ld_kin::{JOINTS, Side};

use super::body::{Program, joints_str, pose_str};
use super::check;
use super::parts::program_parts_with;
use super::tests::{ID, blend, motions, scheduled, sync_lines, target, var};
use super::*;
use crate::error::SchedError;
use crate::handshake::sync_points;
use crate::program::ProgramParams;
use crate::run::RunParams;
use crate::testing::placement;
use crate::timeline::Segment;

/// The masses (kg) of the `set_payload` calls in `text`, with the gripper state (`true`:
/// closed) set by the `set_tool_digital_out` before each.
fn payloads(text: &str) -> Vec<(Option<bool>, f64)> {
    let mut gripper = None;
    let mut out = Vec::new();
    for l in text.lines().map(str::trim_start) {
        if l.starts_with("set_tool_digital_out(0, True)") {
            gripper = Some(true);
        } else if l.starts_with("set_tool_digital_out(0, False)") {
            gripper = Some(false);
        } else if let Some(rest) = l.strip_prefix("set_payload(") {
            let m = rest.split(',').next().and_then(|m| m.parse::<f64>().ok());
            out.push((gripper, m.unwrap_or(f64::NAN)));
        }
    }
    out
}

#[test]
fn the_payload_follows_the_pen_as_in_the_executor_programs() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let params = ProgramParams::default();
    let (without, with) = (params.payload_kg(false), params.payload_kg(true));
    assert!(with > without);
    let whole = programs(pl, tl, &SyncTarget::default(), ID);
    let split = program_parts_with(pl, tl, &SyncTarget::default(), ID, 150);
    for side in Side::BOTH {
        // set once at the start, then after every pick and place, with the pen's mass
        // exactly while the gripper holds one
        let got = payloads(&whole[side]);
        let grips = whole[side]
            .lines()
            .filter(|l| l.trim_start().starts_with("set_tool_digital_out(0, "))
            .count();
        assert_eq!(got.len(), grips, "{side}");
        assert!(got.len() > 2, "{side}: no pen change");
        for (g, m) in &got {
            let want = if *g == Some(true) { with } else { without };
            assert!(
                (m - want).abs() < 5e-4,
                "{side}: {m} kg with the gripper {g:?}"
            );
        }
        // the executor's program sets the same masses in the same order
        let prog = crate::program::arm_program(pl, tl, side, &params);
        let steps: Vec<f64> = prog
            .steps
            .iter()
            .filter_map(|s| match s {
                crate::program::Step::Payload { mass_kg, cog_m } => {
                    assert_eq!(*cog_m, crate::program::payload_cog_m(&split.arms[side].tcp));
                    Some(*mass_kg)
                }
                _ => None,
            })
            .collect();
        let masses: Vec<f64> = got.iter().map(|g| g.1).collect();
        assert_eq!(steps.len(), masses.len(), "{side}");
        assert!(steps.iter().zip(&masses).all(|(a, b)| (a - b).abs() < 5e-4));
        // every part starts with the payload of the gripper state it starts in
        for part in &split.arms[side].parts {
            let first = payloads(&part.text);
            let (g, m) = first.first().copied().unwrap_or((None, f64::NAN));
            let want = if g == Some(true) { with } else { without };
            assert!((m - want).abs() < 5e-4, "{side} part {}", part.number);
        }
    }
    let m = split.manifest();
    assert_eq!(m["left"]["payload"]["with_pen_kg"].as_f64(), Some(with));
    assert_eq!(
        m["right"]["payload"]["without_pen_kg"].as_f64(),
        Some(without)
    );
    assert_eq!(
        m["left"]["payload"]["cog_m"].as_array().map(Vec::len),
        Some(3)
    );
}

#[test]
fn a_part_size_out_of_range_is_refused() {
    for ok in [MIN_MOVES_PER_PART, 150, MAX_MOVES_PER_PART] {
        assert!(matches!(check_max_moves(ok), Ok(n) if n == ok), "{ok}");
    }
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    for bad in [0, MIN_MOVES_PER_PART - 1, MAX_MOVES_PER_PART + 1] {
        let e = program_parts_max(pl, tl, &SyncTarget::default(), ID, bad);
        assert!(
            matches!(
                e,
                Err(SchedError::Param {
                    name: "max_moves_per_part",
                    ..
                })
            ),
            "{bad}: {e:?}"
        );
    }
}

#[test]
fn a_program_that_cannot_be_cut_small_enough_is_refused() {
    // The fixture's strokes are polylines of up to ~55 moves without a stop in between:
    // parts of 20 cannot hold them, parts of 150 can.
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let sync = SyncTarget::default();
    match program_parts_max(pl, tl, &sync, ID, 20) {
        Err(SchedError::PartTooLong {
            file,
            moves,
            max_moves,
            ..
        }) => {
            assert_eq!(max_moves, 20);
            assert!(moves > 20, "{file}: {moves}");
            let cut = program_parts_with(pl, tl, &sync, ID, 20);
            let named = Side::BOTH
                .into_iter()
                .flat_map(|s| cut.arms[s].parts.iter())
                .find(|p| p.file == file);
            assert_eq!(named.map(|p| p.moves), Some(moves), "{file}");
        }
        other => panic!("expected PartTooLong, got {other:?}"),
    }
    let fits = program_parts_max(pl, tl, &sync, ID, 150);
    assert!(fits.is_ok(), "{fits:?}");
}

#[test]
fn parts_hold_at_most_the_limit_and_continue_where_the_last_ended() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let sync = SyncTarget::default();
    let whole = programs(pl, tl, &sync, ID);
    let max = 150;
    let split = program_parts_with(pl, tl, &sync, ID, max);
    let hash = var(&whole[Side::Left], "LD_PLAN_HASH").unwrap_or_default();
    assert_eq!(split.plan_hash, hash);
    for side in Side::BOTH {
        let parts = &split.arms[side].parts;
        assert!(parts.len() > 2, "{side}: {} parts", parts.len());
        let (mut all_moves, mut all_syncs) = (Vec::new(), Vec::new());
        let mut before: Option<&Part> = None;
        for (k, part) in parts.iter().enumerate() {
            let n = k + 1;
            let text = &part.text;
            let stats = check::check(text).unwrap_or_else(|e| panic!("{side} {n}: {e}"));
            assert!(
                stats.motions <= max,
                "{side} part {n}: {} moves",
                stats.motions
            );
            assert_eq!(stats.motions, part.moves, "{side} {n}");
            assert_eq!(part.file, format!("{side}.{n:03}.script"));
            assert!(text.starts_with(&format!("def {side}_drawing_{n:03}():\n")));
            assert_eq!(var(text, "LD_RUN_ID"), Some(ID.to_string().as_str()));
            assert_eq!(var(text, "LD_PLAN_HASH"), Some(hash));
            assert_eq!(var(text, "LD_PART"), Some(n.to_string().as_str()));
            assert_eq!(
                var(text, "LD_PARTS"),
                Some(parts.len().to_string().as_str())
            );
            assert!(text.contains("to_str(LD_PART)"), "the hello names the part");
            assert_eq!(part.fnv1a64, fnv1a64(text.as_bytes()));
            let last = n == parts.len();
            let end_line = format!("  ld_send(\"part {side} {n} {}\")", part.done_at_end);
            assert_eq!(text.contains(&end_line), !last, "{side} {n}");
            assert_eq!(text.contains("  ld_send(\"bye\")"), last, "{side} {n}");
            // the hello's entry: the count the part before ended with; the position check
            // at where it ended
            let entry = before.map_or(0, |b| b.done_at_end);
            assert_eq!(part.entry, entry, "{side} {n}");
            assert_eq!(var(text, "LD_ENTRY"), Some(entry.to_string().as_str()));
            let at = format!("  ld_at({})", joints_str(&part.start_q));
            assert!(text.contains(&at), "{side} {n}: no {at}");
            let mut m = motions(text);
            if let Some(prev) = before {
                // a part after the first goes first to where the one before stopped
                let resume = m.remove(0);
                assert!(resume.starts_with("movej("), "{resume}");
                let prev_moves = motions(&prev.text);
                let stop = prev_moves.last().copied().unwrap_or_default();
                assert_eq!(blend(stop), Some(0.0), "{side} {n}: {stop} does not stop");
                // the pose it goes to through the controller's inverse kinematics, and
                // where the last part stopped: a pose, or nominal joints
                assert!(resume.starts_with("movej(get_inverse_kin(p["), "{resume}");
                let at = target(resume);
                let there = if stop.starts_with("movej([") {
                    let arm = tl.arm(side);
                    let prog = Program::new(pl, arm, side, &[]);
                    let mut q = [0.0; JOINTS];
                    q.copy_from_slice(&target(stop));
                    target(&pose_str(&prog.tip_pose(&q)))
                } else {
                    target(stop)
                };
                // the position, and the rotation angle (its axis may flip sign near pi)
                let angle = |v: &[f64; 6]| v[3..].iter().map(|x| x * x).sum::<f64>().sqrt();
                for j in 0..3 {
                    assert!(
                        (at[j] - there[j]).abs() < 2e-6,
                        "{side} {n}: {resume} after {stop}: {at:?} vs {there:?}"
                    );
                }
                assert!((angle(&at) - angle(&there)).abs() < 1e-5, "{side} {n}");
                // never mid-stroke here: every part starts at a segment
                let after_resume = text.split("# where part").nth(1).unwrap_or_default();
                let next = after_resume.lines().nth(1).unwrap_or_default();
                assert!(
                    next.starts_with("  # t = "),
                    "{side} {n}: starts at {next:?}"
                );
                assert_eq!(
                    prev.done_at_end,
                    part.syncs
                        .map_or(prev.done_at_end, |s| s.0.min(prev.done_at_end))
                );
            }
            all_moves.extend(m);
            all_syncs.extend(sync_lines(text));
            before = Some(part);
        }
        // nothing lost, nothing doubled, the order kept
        assert_eq!(all_moves, motions(&whole[side]), "{side}");
        assert_eq!(all_syncs, sync_lines(&whole[side]), "{side}");
        assert_eq!(
            split.arms[side].windows,
            parts.last().map_or(0, |p| p.done_at_end)
        );
    }
}

#[test]
fn a_program_that_fits_is_one_part_with_the_whole_text() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let sync = SyncTarget::default();
    let whole = programs(pl, tl, &sync, ID);
    let split = program_parts(pl, tl, &sync, ID);
    for side in Side::BOTH {
        let parts = &split.arms[side].parts;
        assert_eq!(parts.len(), 1, "{side}");
        assert_eq!(parts[0].text, whole[side]);
        assert_eq!(parts[0].file, format!("{side}.001.script"));
        assert!(parts[0].moves <= MAX_MOVES_PER_PART);
    }
    let m = split.manifest();
    assert_eq!(
        m,
        program_parts(pl, tl, &sync, ID).manifest(),
        "deterministic"
    );
    assert_eq!(m["run_id"], ID.to_string());
    assert_eq!(m["max_moves_per_part"], MAX_MOVES_PER_PART);
    let first = &m["left"]["parts"][0];
    assert_eq!(first["file"], "left.001.script");
    assert_eq!(first["bytes"], whole[Side::Left].len());
    assert_eq!(first["fnv1a64"], fnv1a64(whole[Side::Left].as_bytes()));
    assert!(first["last_sync"].as_u64().is_some_and(|w| w > 0));
    assert_eq!(m["left"]["tcp"].as_array().map(Vec::len), Some(6));
}

#[test]
fn a_long_segment_is_cut_at_its_sync_points() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let sync = SyncTarget::default();
    let whole = programs(pl, tl, &sync, ID);
    let max = 60; // below a stroke's moves: the cuts fall inside segments
    let split = program_parts_with(pl, tl, &sync, ID, max);
    for side in Side::BOTH {
        let parts = &split.arms[side].parts;
        let mut syncs = Vec::new();
        let mut inside = 0;
        for part in parts {
            let stats = check::check(&part.text).unwrap_or_else(|e| panic!("{side}: {e}"));
            assert!(
                stats.motions <= max,
                "{side} part {}: {}",
                part.number,
                stats.motions
            );
            syncs.extend(sync_lines(&part.text));
            let body = part.text.split("# where part").nth(1).unwrap_or_default();
            inside += usize::from(
                !body
                    .lines()
                    .nth(1)
                    .unwrap_or_default()
                    .starts_with("  # t = "),
            );
        }
        assert!(inside > 0, "{side}: no cut inside a segment");
        assert_eq!(syncs, sync_lines(&whole[side]), "{side}");
    }
}

/// Moves per arm before and after merging on a 120-stroke synthetic plan (a figure for
/// the notes): `cargo test --workspace --lib -- --ignored moves_on_a_bigger_plan
/// --nocapture`.
#[test]
#[ignore = "a measurement (a few seconds in a debug build)"]
fn moves_on_a_bigger_plan() {
    let scene = ld_core::synthetic::scene(128, 128);
    let params = ld_core::PlanParams {
        n: 120,
        k: Some(3),
        ..ld_core::PlanParams::default()
    };
    let plan = match ld_core::plan_scene(&scene, &params, &mut |_, _, _| {}) {
        Ok(out) => out.plan,
        Err(e) => panic!("plan: {e}"),
    };
    let p = placement();
    let mut rp = RunParams::for_placement(p);
    rp.single_arm = false;
    let run = match crate::run::run(&plan, p, &rp) {
        Ok(r) => r,
        Err(e) => panic!("schedule: {e}"),
    };
    let tl = &run.schedule.timeline;
    let sync = SyncTarget::default();
    let after = programs(p, tl, &sync, ID);
    println!(
        "makespan {:.2} s, pen changes {:?}",
        tl.makespan_s(),
        run.schedule.pen_changes
    );
    let t0 = std::time::Instant::now();
    let points = sync_points(tl);
    println!(
        "sync points of both arms in {:.3} s ({} + {} windows)",
        t0.elapsed().as_secs_f64(),
        crate::handshake::windows(tl.arm(Side::Left)).len(),
        crate::handshake::windows(tl.arm(Side::Right)).len()
    );
    // the same run eight times over, about the demo's windows per arm
    let mut tiled = tl.clone();
    let span = tl.makespan_s();
    for side in Side::BOTH {
        let arm = &mut tiled.arms[side];
        let one = std::mem::take(&mut arm.segments);
        for k in 0..8 {
            arm.segments.extend(one.iter().map(|s| Segment {
                t0_s: s.t0_s + k as f64 * span,
                ..s.clone()
            }));
        }
    }
    let t0 = std::time::Instant::now();
    let tiled_points = sync_points(&tiled);
    println!(
        "sync points of the run tiled 8 times in {:.3} s ({} + {} windows, {} + {} points)",
        t0.elapsed().as_secs_f64(),
        crate::handshake::windows(tiled.arm(Side::Left)).len(),
        crate::handshake::windows(tiled.arm(Side::Right)).len(),
        tiled_points.left.len(),
        tiled_points.right.len()
    );
    for side in Side::BOTH {
        let awaited = points[side].iter().filter(|q| q.report).count();
        let stops = after[side]
            .lines()
            .filter(|l| l.trim_start().starts_with("move") && l.ends_with("r=0.000000)"))
            .count();
        println!(
            "{side}: {} sync points, {awaited} of them awaited by the other arm; {stops} moves with r=0",
            points[side].len()
        );
        let stats = |t: &str| check::check(t).unwrap_or_else(|e| panic!("{side}: {e}"));
        let a = stats(&after[side]);
        println!(
            "{side}: {} strokes; movel {}, movej {}, moves {}, ld_sync {}",
            run.summary.strokes[side], a.movel, a.movej, a.motions, a.syncs
        );
        assert!(a.motions > 0);
    }
    let split = program_parts(p, tl, &sync, ID);
    for side in Side::BOTH {
        let moves: Vec<usize> = split.arms[side].parts.iter().map(|q| q.moves).collect();
        println!(
            "{side}: {} parts of at most {MAX_MOVES_PER_PART} moves: {moves:?}",
            moves.len()
        );
        assert!(moves.iter().all(|&m| m <= MAX_MOVES_PER_PART));
    }
}

/// What the position check of a part's text does with the arm's actual joints `actual`: the
/// popup's joint name if it halts, `None` if the part goes on. A small interpreter of the
/// generated `ld_at` / `ld_joint_at` (the forms the writer emits), reading their tolerance,
/// their joints and the `ld_at(...)` call of the part's start from the text itself.
fn position_check_of(text: &str, actual: &[f64; JOINTS]) -> Result<Option<String>, String> {
    let block = |head: &str| -> Result<Vec<&str>, String> {
        let rest = text.split(head).nth(1).ok_or(format!("no {head:?}"))?;
        Ok(rest
            .split("\n  end\n")
            .next()
            .unwrap_or_default()
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty())
            .collect())
    };
    let joint_at = block("  def ld_joint_at(joint, actual, want):\n")?;
    let tol: f64 = joint_at
        .first()
        .and_then(|l| l.strip_prefix("if norm(actual - want) > "))
        .and_then(|l| l.strip_suffix(':'))
        .and_then(|t| t.parse().ok())
        .ok_or(format!("no tolerance test in {joint_at:?}"))?;
    let halt = joint_at.get(1).copied().unwrap_or_default();
    if !(halt.starts_with("ld_halt(str_cat(LD_ARM, str_cat(\" part \", str_cat(to_str(LD_PART)")
        && halt.contains("str_cat(joint,"))
    {
        return Err(format!(
            "the popup does not name the part and the joint: {halt}"
        ));
    }
    let at = block("  def ld_at(q):\n")?;
    if at.first() != Some(&"local actual = get_actual_joint_positions()") {
        return Err(format!("ld_at does not read the actual joints: {at:?}"));
    }
    let want = text
        .lines()
        .find_map(|l| l.strip_prefix("  ld_at("))
        .map(|l| target(l.split(')').next().unwrap_or_default()))
        .ok_or("no ld_at call")?;
    for l in &at[1..] {
        let args = l
            .strip_prefix("ld_joint_at(\"")
            .and_then(|a| a.strip_suffix(')'))
            .ok_or(format!("not a joint check: {l}"))?;
        let (name, rest) = args.split_once("\", ").ok_or(format!("no name: {l}"))?;
        let idx = |prefix: &str, s: &str| -> Option<usize> {
            s.trim()
                .strip_prefix(prefix)?
                .strip_suffix(']')?
                .parse()
                .ok()
        };
        let (a, w) = rest.split_once(',').ok_or(format!("no joints: {l}"))?;
        let (Some(ja), Some(jw)) = (idx("actual[", a), idx("q[", w)) else {
            return Err(format!("bad joints: {l}"));
        };
        if ja != jw || ja >= JOINTS {
            return Err(format!("compares joint {ja} with {jw}: {l}"));
        }
        if (actual[ja] - want[jw]).abs() > tol {
            return Ok(Some(name.to_owned()));
        }
    }
    Ok(None)
}

#[test]
fn a_part_that_starts_away_from_its_expected_joints_halts() {
    let (pl, tl) = (placement(), &scheduled().schedule.timeline);
    let split = program_parts_with(pl, tl, &SyncTarget::default(), ID, 150);
    let m = split.manifest();
    for side in Side::BOTH {
        let parts = &split.arms[side].parts;
        assert!(parts.len() > 1, "{side}");
        for (k, part) in parts.iter().enumerate() {
            let text = &part.text;
            let q = part.start_q;
            let listed: Vec<f64> = m[side.name()]["parts"][k]["start_q"]
                .as_array()
                .map(|a| a.iter().filter_map(serde_json::Value::as_f64).collect())
                .unwrap_or_default();
            assert_eq!(listed, q.to_vec(), "{side} {}: scripts.json", part.number);
            assert_eq!(
                position_check_of(text, &q),
                Ok(None),
                "{side} {}",
                part.number
            );
            for (j, name) in [(0, "1 (base)"), (2, "3 (elbow)"), (5, "6 (wrist 3)")] {
                let mut off = q;
                off[j] += 0.009;
                assert_eq!(position_check_of(text, &off), Ok(None), "{side}: 9 mrad");
                off[j] = q[j] - 0.011;
                assert_eq!(
                    position_check_of(text, &off),
                    Ok(Some(name.to_owned())),
                    "{side} {}: joint {j} 11 mrad off",
                    part.number
                );
            }
            // nothing moves before the check
            let check = text.find("\n  ld_at([").unwrap_or(usize::MAX);
            let first_move = text.find("\n  movej(").unwrap_or(0);
            assert!(check < first_move, "{side} {}", part.number);
        }
    }
    // the interpreter sees a broken check
    let text = &split.arms.left.parts[1].text;
    let looser = text.replacen(
        "norm(actual - want) > 0.01:",
        "norm(actual - want) > 0.1:",
        1,
    );
    let mut off = split.arms.left.parts[1].start_q;
    off[1] += 0.05;
    assert_eq!(
        position_check_of(text, &off),
        Ok(Some("2 (shoulder)".into()))
    );
    assert_eq!(position_check_of(&looser, &off), Ok(None));
    let swapped = text.replacen("actual[1], q[1]", "actual[1], q[2]", 1);
    assert!(position_check_of(&swapped, &off).is_err());
}
