//! Concurrent use through the real binary: two `ld-cli plan` or `run` jobs on one output folder
//! (the second fails at once with exit code 4 and one line naming the holder; the first's
//! outputs are all there is), and an output folder removed while a job runs (exit code 4,
//! nothing written, the folder not made again).
//!
//! The first job is held inside its perception step by a fake sidecar that waits for a file,
//! so the tests do not depend on how long anything takes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::sidecar::{fake_sidecar, photo};
use common::{ld_cli, s, scene_file};

/// Exit code of a job whose output folder is in use or was removed (README, "Exit codes").
const EXIT_OUTPUT_CONFLICT: i32 = 4;

/// A job held in its perception step until [`Held::release`].
struct Held {
    child: Child,
    started: PathBuf,
    go: PathBuf,
}

impl Held {
    /// Starts `ld-cli CMD photo -o OUT` with a sidecar that waits for `dir/go`; returns once
    /// the sidecar runs (the job then holds OUT).
    fn start(cmd: &str, dir: &Path, out: &Path) -> Self {
        let good = scene_file(dir, 32, 24);
        let started = dir.join("started");
        let go = dir.join("go");
        let python = fake_sidecar(
            dir,
            &format!(
                "touch {started}\nwhile [ ! -e {go} ]; do sleep 0.05; done\ncp {good} \"$out\" || exit 1\necho '{{\"ok\": true}}'",
                started = s(&started),
                go = s(&go),
                good = s(&good),
            ),
        );
        let child = Command::new(env!("CARGO_BIN_EXE_ld-cli"))
            .args([cmd, s(&photo(dir)), "--python", s(&python)])
            .args(["-n", "20", "-k", "3", "--no-gif", "-o", s(out)])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let held = Self { child, started, go };
        held.wait_for_sidecar();
        held
    }

    /// Waits (a generous guard, not a measured time) until the sidecar has started.
    fn wait_for_sidecar(&self) {
        let guard = Instant::now() + Duration::from_secs(120);
        while !self.started.exists() {
            assert!(
                Instant::now() < guard,
                "the held job never reached its sidecar"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// Lets the sidecar finish; returns how the job ended.
    fn release(self) -> Output {
        std::fs::write(&self.go, b"").unwrap();
        self.child.wait_with_output().unwrap()
    }
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn one_line(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr).into_owned();
    assert_eq!(text.trim_end().lines().count(), 1, "not one line: {text}");
    assert!(!text.contains("panicked") && !text.contains("RUST_BACKTRACE"));
    text
}

/// What `cmd` writes on its own, from the photo: the files the winner must leave.
fn outputs_of(cmd: &str) -> Vec<String> {
    let mut want: Vec<String> = [
        "overdraw.png",
        "painting.png",
        "plan.json",
        "plan.mcap",
        "plan.svg",
        "progress",
        "scene.npz",
    ]
    .map(String::from)
    .to_vec();
    if cmd == "run" {
        want.extend(
            [
                "executor",
                "rack.md",
                "rack.svg",
                "run.mcap",
                "run_summary.json",
                "scripts",
                "timings.json",
            ]
            .map(String::from),
        );
    }
    want.sort();
    want
}

fn second_job_on_a_folder_in_use_fails_and_the_first_wins(cmd: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let first = Held::start(cmd, dir.path(), &out);

    // The second job (on a scene, so it would have written no scene.npz) loses at once.
    let other = tempfile::tempdir().unwrap();
    let scene = scene_file(other.path(), 40, 30);
    let second = ld_cli(&[
        cmd,
        "--scene",
        s(&scene),
        "-n",
        "30",
        "-k",
        "3",
        "-o",
        s(&out),
    ]);
    assert_eq!(second.status.code(), Some(EXIT_OUTPUT_CONFLICT), "{cmd}");
    let msg = one_line(&second.stderr);
    assert!(
        msg.contains(s(&out)) && msg.contains(&format!("pid {}", first.child.id())),
        "{msg}"
    );
    assert!(
        names(&out).iter().all(|n| n.starts_with('.')),
        "the loser wrote into the folder: {:?}",
        names(&out)
    );

    let done = first.release();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    assert_eq!(names(&out), outputs_of(cmd), "mixed or missing outputs");
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["meta"]["n"], 20, "the plan is not the winner's");

    // Free again: a job after it runs (and replaces the outputs it writes).
    let after = ld_cli(&[
        cmd,
        "--scene",
        s(&scene),
        "-n",
        "30",
        "-k",
        "3",
        "-o",
        s(&out),
    ]);
    assert!(
        after.status.success(),
        "{}",
        String::from_utf8_lossy(&after.stderr)
    );
}

#[test]
fn a_second_plan_on_a_folder_in_use_fails_and_the_first_wins() {
    second_job_on_a_folder_in_use_fails_and_the_first_wins("plan");
}

#[test]
fn a_second_run_on_a_folder_in_use_fails_and_the_first_wins() {
    second_job_on_a_folder_in_use_fails_and_the_first_wins("run");
}

fn a_folder_removed_mid_job_fails_it_and_nothing_is_written(cmd: &str) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let job = Held::start(cmd, dir.path(), &out);
    std::fs::remove_dir_all(&out).unwrap();
    let done = job.release();
    assert_eq!(done.status.code(), Some(EXIT_OUTPUT_CONFLICT), "{cmd}");
    let msg = one_line(&done.stderr);
    assert!(
        msg.contains(&format!(
            "output folder {} was removed during the run",
            s(&out)
        )),
        "{msg}"
    );
    assert!(!out.exists(), "{cmd} made the removed folder again");

    // Removed and made again by someone else: the new folder gets nothing of the job.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let job = Held::start(cmd, dir.path(), &out);
    std::fs::remove_dir_all(&out).unwrap();
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("theirs.txt"), b"x").unwrap();
    let done = job.release();
    assert_eq!(done.status.code(), Some(EXIT_OUTPUT_CONFLICT), "{cmd}");
    one_line(&done.stderr);
    assert_eq!(names(&out), vec!["theirs.txt"]);
}

#[test]
fn a_plan_whose_folder_is_removed_fails_and_writes_nothing() {
    a_folder_removed_mid_job_fails_it_and_nothing_is_written("plan");
}

#[test]
fn a_run_whose_folder_is_removed_fails_and_writes_nothing() {
    a_folder_removed_mid_job_fails_it_and_nothing_is_written("run");
}
