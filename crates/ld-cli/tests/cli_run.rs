//! Runs the real `ld-cli run` binary on a small synthetic scene: it writes everything `plan`
//! writes plus run.mcap, scripts/ (each arm's URScript parts, which pass ld-sched's URScript
//! grammar check, and their manifest scripts.json), executor/ (each arm's program for the
//! PC-side executor, exactly the programs of the run as scheduled with the options given, and
//! their manifest programs.json) and a JSON summary; it also runs an existing plan.mcap. Bad
//! input (cells out of reach, a rack in the other arm's half, a colour without a rack slot, a
//! plan of the wrong version, a corrupt plan) exits 2 with one line on stderr and leaves no
//! run.mcap; so does a run whose exported motion strays from the verified run (the one line
//! names the arm, the program, its step and the distance) — and nothing is written.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
/// ld-sched's URScript grammar check (test-only there, so included by path).
#[allow(dead_code)]
#[path = "../../ld-sched/src/urscript/check.rs"]
mod urscript_check;

use std::path::{Path, PathBuf};

use common::{ld_cli, s, scene_file};
use ld_sched::urscript::fnv1a64;
use ld_sched::{PerArm, ProgramParams, RunParams, arm_program};

#[test]
fn run_writes_everything_and_reruns_its_plan() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 64, 64);
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-n",
        "30",
        "-k",
        "3",
        "-o",
        s(&out),
        "--no-gif",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for f in [
        "painting.png",
        "plan.mcap",
        "plan.json",
        "plan.svg",
        "run.mcap",
        "scripts/left.001.script",
        "scripts/right.001.script",
        "scripts/scripts.json",
        "executor/programs.json",
        "executor/left.json",
        "executor/right.json",
        "run_summary.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let makespan = v["makespan_s"].as_f64().unwrap();
    let single = v["single_arm_makespan_s"].as_f64().unwrap();
    assert!(makespan > 0.0 && single > 0.0, "{v}");
    assert_eq!(
        v["strokes"]["left"].as_u64().unwrap() + v["strokes"]["right"].as_u64().unwrap(),
        30
    );
    assert!(
        v["min_separation"]["distance_mm"].as_f64().unwrap()
            >= v["arm_margin_mm"].as_f64().unwrap()
    );
    assert!(v["max_joint_speed"]["rad_s"].as_f64().unwrap() > 0.0);
    // every part the manifest lists is there, as it says, and passes the grammar check
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("scripts/scripts.json")).unwrap()).unwrap();
    assert_eq!(manifest["run_id"], v["run_id"]);
    assert_eq!(v["scripts"], s(&out.join("scripts/scripts.json")));
    let max = manifest["max_moves_per_part"].as_u64().unwrap();
    assert_eq!(max, 2000);
    for side in ["left", "right"] {
        let parts = manifest[side]["parts"].as_array().unwrap();
        assert_eq!(v["script_parts"][side], parts.len());
        assert!(!parts.is_empty(), "{side}");
        let mut syncs = 0;
        for part in parts {
            let file = part["file"].as_str().unwrap();
            let text = std::fs::read_to_string(out.join("scripts").join(file)).unwrap();
            assert_eq!(part["bytes"], text.len(), "{file}");
            let stats = urscript_check::check(&text).unwrap_or_else(|e| panic!("{file}: {e}"));
            assert!(stats.motions as u64 <= max, "{file}: {stats:?}");
            assert_eq!(part["moves"], stats.motions, "{file}");
            assert!(text.contains(&format!("LD_PLAN_HASH = {}", manifest["plan_hash"])));
            syncs += stats.syncs;
        }
        assert!(syncs > 0, "{side}: sync points");
    }
    // the executor's programs carry the scripts' run id and plan hash, each file as listed
    let programs: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("executor/programs.json")).unwrap())
            .unwrap();
    assert_eq!(programs["format"], "layered-depth programs 1");
    assert_eq!(programs["run_id"], v["run_id"]);
    assert_eq!(programs["plan_hash"], manifest["plan_hash"]);
    assert_eq!(programs["cell_hash"].as_str().unwrap().len(), 16);
    for side in ["left", "right"] {
        let entry = &programs[side];
        let bytes =
            std::fs::read(out.join("executor").join(entry["file"].as_str().unwrap())).unwrap();
        assert_eq!(entry["bytes"], bytes.len(), "{side}");
        assert_eq!(entry["fnv1a64"], fnv1a64(&bytes).as_str(), "{side}");
        let program: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        assert_eq!(program["side"], side);
        assert_eq!(entry["steps"], program["steps"].as_array().unwrap().len());
        assert_eq!(entry["windows"], program["windows"]);
    }
    let mcap = std::fs::read(out.join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&mcap)
        .unwrap()
        .expect("summary section");
    assert!(!summary.chunk_indexes.is_empty());
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    for t in [
        "/left/joint_states",
        "/right/joint_states",
        "/tf",
        "/scene",
        "/canvas/image",
        "/plan/meta",
        "/plan/stroke",
    ] {
        assert!(topics.contains(&t), "{t} missing from {topics:?}");
    }

    // the same plan again, from its plan.mcap: the same schedule; in parts of at most 100
    // moves, each listed and within it
    let out2 = dir.path().join("out2");
    let plan = out.join("plan.mcap");
    let o = ld_cli(&[
        "run",
        s(&plan),
        "-o",
        s(&out2),
        "--json",
        "--max-moves-per-part",
        "100",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v2: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v2["makespan_s"], v["makespan_s"]);
    assert!(
        !out2.join("painting.png").exists(),
        "a plan input is not re-planned"
    );
    assert!(out2.join("run.mcap").is_file());
    let scripts = out2.join("scripts");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(scripts.join("scripts.json")).unwrap()).unwrap();
    assert_eq!(manifest["max_moves_per_part"], 100);
    for side in ["left", "right"] {
        let parts = manifest[side]["parts"].as_array().unwrap();
        assert!(parts.len() > 1, "{side}: {} part(s)", parts.len());
        for (k, part) in parts.iter().enumerate() {
            let name = format!("{side}.{:03}.script", k + 1);
            assert_eq!(part["file"], name.as_str());
            let text = std::fs::read_to_string(scripts.join(&name)).unwrap();
            let stats = urscript_check::check(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert!(stats.motions <= 100, "{name}: {} moves", stats.motions);
            let last = k + 1 == parts.len();
            assert_eq!(text.contains("  ld_send(\"bye\")"), last, "{name}");
        }
    }
    // again into the same folder in one part each: no part of the run before is left
    let o = ld_cli(&["run", s(&plan), "-o", s(&out2)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut left: Vec<String> = std::fs::read_dir(&scripts)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["left.001.script", "right.001.script", "scripts.json"]
    );
    // below 20 or above the controller limit is refused
    for bad in ["19", "2001"] {
        let o = ld_cli(&[
            "run",
            s(&plan),
            "-o",
            s(&dir.path().join("bad")),
            "--max-moves-per-part",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
    }
}

#[test]
fn one_arm_draws_everything_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 64, 64);
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-n",
        "20",
        "-k",
        "2",
        "-o",
        s(&out),
        "--no-gif",
        "--json",
        "--arms",
        "left",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["arms"], "left", "{v}");
    assert_eq!(v["strokes"]["left"], 20);
    assert_eq!(v["strokes"]["right"], 0);
    assert_eq!(v["pen_changes"]["right"], 0);
    assert!(v["two_arm_makespan_s"].is_null());
    // the right arm's program draws nothing
    let right = std::fs::read_to_string(out.join("scripts/right.001.script")).unwrap();
    assert!(!right.contains("Stroke {"), "{right}");
    let left = std::fs::read_to_string(out.join("scripts/left.001.script")).unwrap();
    assert!(left.contains("Stroke {"));
    // a bad choice: one line, exit 2, nothing written
    let bad = dir.path().join("bad");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-o",
        s(&bad),
        "--arms",
        "middle",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(!bad.exists());
    // the handshake coordinator's address goes into both scripts; a bad one is refused
    let out = dir.path().join("sync");
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-n",
        "10",
        "-k",
        "2",
        "-o",
        s(&out),
        "--no-gif",
        "--sync",
        "10.1.2.3:4567",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for side in ["left", "right"] {
        let text = std::fs::read_to_string(out.join(format!("scripts/{side}.001.script"))).unwrap();
        assert!(text.contains("LD_SYNC_HOST = \"10.1.2.3\""), "{side}");
        assert!(text.contains("LD_SYNC_PORT = 4567"), "{side}");
        // no open-loop waits but the gripper's (the schedule holds the arm in the slot)
        assert!(
            text.lines()
                .filter(|l| l.starts_with("  sleep("))
                .all(|l| l.starts_with("  sleep(0.5)  # the gripper ")),
            "{side}: an open-loop wait"
        );
    }
    let o = ld_cli(&[
        "run",
        "--scene",
        s(&scene),
        "-o",
        s(&bad),
        "--sync",
        "a b:1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--sync"));
    assert!(!bad.exists());
}

/// `ld-cli plan` of the synthetic 64 × 64 scene (`n` strokes, 3 colours, `extra` options) in a
/// folder of `dir` named after them; the path of its plan.mcap.
fn plan_of(dir: &Path, n: &str, extra: &[&str]) -> PathBuf {
    let scene = scene_file(dir, 64, 64);
    let out = dir.join(format!("plan-{n}-{}", extra.join("")));
    let mut args = vec!["plan", "--scene", s(&scene), "-n", n, "-k", "3"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", s(&out), "--no-gif"]);
    let o = ld_cli(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out.join("plan.mcap")
}

#[test]
fn the_executor_gets_the_programs_of_the_run_as_scheduled() {
    let dir = tempfile::tempdir().unwrap();
    let plan_mcap = plan_of(dir.path(), "30", &[]);
    let out = dir.path().join("out");
    let o = ld_cli(&[
        "run",
        s(&plan_mcap),
        "-o",
        s(&out),
        "--centre-band-mm",
        "20",
        "--arms",
        "both",
        "--no-single-arm",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // no one-arm schedule was made: the terminal says so instead of a NaN
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("no one-arm comparison") && !stderr.contains("NaN"),
        "{stderr}"
    );
    // the same run through ld-sched, with and without the options
    let plan = ld_core::plan_io::read_plan(&plan_mcap).unwrap();
    let placement = ld_kin::Placement::default_cell().unwrap();
    let programs_of = |band_mm: f64| {
        let mut params = RunParams::for_placement(&placement);
        params.sched.centre_band_mm = band_mm;
        params.single_arm = false;
        params.arms = ld_sched::Arms::Both;
        let run = ld_sched::run(&plan, &placement, &params).unwrap();
        PerArm::from_fn(|side| {
            let p = arm_program(
                &placement,
                &run.schedule.timeline,
                side,
                &ProgramParams::default(),
            );
            serde_json::to_vec(&p).unwrap()
        })
    };
    let (banded, plain) = (programs_of(20.0), programs_of(0.0));
    for side in ld_kin::Side::BOTH {
        let written = std::fs::read(out.join(format!("executor/{side}.json"))).unwrap();
        assert!(written == banded[side], "{side}: not the run's program");
    }
    assert!(
        banded.left != plain.left || banded.right != plain.right,
        "the centre band changes nothing in this plan: the test shows nothing"
    );
}

fn expect_bad(args: &[&str], out: &Path, needle: &str) {
    let o = ld_cli(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains(needle),
        "{args:?}: expected '{needle}' in: {err}"
    );
    assert!(!out.join("run.mcap").exists(), "partial run.mcap left");
}

#[test]
fn bad_input_exits_2_with_one_line_and_no_run() {
    let dir = tempfile::tempdir().unwrap();
    // a plan to reuse
    let plan_mcap = plan_of(dir.path(), "20", &[]);
    let planned = plan_mcap.parent().unwrap().to_path_buf();
    let out = dir.path().join("out");
    let cell = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };

    let far = cell("far.toml", "[canvas]\norigin_m = [-0.08, 0.9, 0.0]\n");
    expect_bad(
        &["run", s(&plan_mcap), "--cell", s(&far), "-o", s(&out)],
        &out,
        "out of reach",
    );
    let rack = cell(
        "rack.toml",
        "[arms.left.rack]\norigin_m = [0.05, -0.40, 0.0]\n",
    );
    expect_bad(
        &["run", s(&plan_mcap), "--cell", s(&rack), "-o", s(&out)],
        &out,
        "other arm's half",
    );
    let slots = cell(
        "slots.toml",
        "[arms.left.rack]\nslots = 1\n[arms.right.rack]\nslots = 1\n",
    );
    expect_bad(
        &["run", s(&plan_mcap), "--cell", s(&slots), "-o", s(&out)],
        &out,
        "no slot",
    );
    // Three colours at two widths are up to six pens: a rack of three slots lacks some.
    let pens = plan_of(dir.path(), "40", &["--widths", "16,6"]);
    let three = cell(
        "three.toml",
        "[arms.left.rack]\nslots = 3\n[arms.right.rack]\nslots = 3\n",
    );
    expect_bad(
        &["run", s(&pens), "--cell", s(&three), "-o", s(&out)],
        &out,
        ".rack.slots); ",
    );
    // tool shapes reaching into the canvas when the pen touches it; a tilt that puts part
    // of the reach area out of reach
    let probe = cell(
        "probe.toml",
        "[[tool.box]]\ncentre_mm = [0.0, 0.0, 100.0]\nsize_mm = [10.0, 10.0, 60.0]\n",
    );
    expect_bad(
        &["run", s(&plan_mcap), "--cell", s(&probe), "-o", s(&out)],
        &out,
        "tool.box[0]",
    );
    let tilt = cell(
        "tilt.toml",
        "[pen]\ntilt_deg = 45.0\n[arms.left]\nbase_origin_m = [-0.40, 0.0, 0.0]\n[arms.right]\nbase_origin_m = [0.40, 0.0, 0.0]\n",
    );
    expect_bad(
        &["run", s(&plan_mcap), "--cell", s(&tilt), "-o", s(&out)],
        &out,
        "pen.tilt_deg",
    );
    // a plan of another version
    let json = std::fs::read_to_string(planned.join("plan.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&json).unwrap();
    v["meta"]["version"] = 2.into();
    let v2 = dir.path().join("v2.json");
    std::fs::write(&v2, v.to_string()).unwrap();
    expect_bad(&["run", s(&v2), "-o", s(&out)], &out, "version");
    // a corrupt plan.mcap
    let bytes = std::fs::read(&plan_mcap).unwrap();
    let corrupt = dir.path().join("corrupt.mcap");
    std::fs::write(&corrupt, &bytes[..bytes.len() / 2]).unwrap();
    expect_bad(&["run", s(&corrupt), "-o", s(&out)], &out, "plan");
    assert!(!out.exists(), "a failed run left its output folder");
}

#[test]
fn a_run_whose_exported_motion_strays_is_refused_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let plan_mcap = plan_of(dir.path(), "20", &[]);
    let out = dir.path().join("out");
    // the executor's pen-down waypoints 20 mm off the planned path: the controller's movel
    // would leave the verified trajectory, and the motion check says where
    let o = ld_cli(&[
        "run",
        s(&plan_mcap),
        "--executor-tolerance-mm",
        "20",
        "--no-single-arm",
        "-o",
        s(&out),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let line = err.trim();
    assert_eq!(line.lines().count(), 1, "{err}");
    // "<arm> arm, executor/<arm>.json step <n>: the controller's movel strays from the
    // verified trajectory: <d> mm, at most 1.00 mm"
    let (arm, rest) = line
        .split_once(" arm, ")
        .unwrap_or_else(|| panic!("{line}"));
    assert!(arm.ends_with("left") || arm.ends_with("right"), "{line}");
    let arm = if arm.ends_with("left") {
        "left"
    } else {
        "right"
    };
    let step = rest
        .strip_prefix(&format!("executor/{arm}.json step "))
        .and_then(|r| r.split(':').next())
        .and_then(|n| n.parse::<usize>().ok());
    assert!(step.is_some_and(|n| n >= 1), "{line}");
    assert!(
        line.contains("strays from the verified trajectory"),
        "{line}"
    );
    let distance: f64 = line
        .rsplit(": ")
        .next()
        .and_then(|r| r.split(" mm").next())
        .and_then(|d| d.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(distance > 1.0, "{line}");
    assert!(line.ends_with("at most 1.00 mm"), "{line}");
    assert!(!out.exists(), "a refused run left its output folder");
    // a tolerance that is no distance is bad input of its own
    expect_bad(
        &[
            "run",
            s(&plan_mcap),
            "--executor-tolerance-mm",
            "0",
            "-o",
            s(&out),
        ],
        &out,
        "--executor-tolerance-mm: must be",
    );
}
