//! The hostile-input corpus (tests/corpus, written by tests/corpus/make_corpus.py) through the
//! real binary: every case exits 2 with one line on stderr that names the problem, no panic,
//! no backtrace, and no output written.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn corpus_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus")
}

/// A sidecar that must never be reached: every photo case is refused before it runs.
fn unreachable_sidecar(dir: &Path) -> PathBuf {
    let p = dir.join("python");
    std::fs::write(
        &p,
        "#!/bin/sh\necho 'the corpus sidecar was reached' >&2\nexit 1\n",
    )
    .unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    p
}

#[test]
fn every_corpus_case_exits_2_with_one_line_and_writes_nothing() {
    let corpus = corpus_dir();
    let files = corpus.join("files");
    let cases: Vec<Value> =
        serde_json::from_str(&std::fs::read_to_string(corpus.join("cases.json")).unwrap()).unwrap();
    assert!(cases.len() >= 30, "only {} cases", cases.len());
    let tmp = tempfile::tempdir().unwrap();
    let python = unreachable_sidecar(tmp.path());
    let mut failures = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let name = case["name"].as_str().unwrap();
        let expect = case["expect"].as_str().unwrap();
        let out = tmp.path().join(format!("out-{i}"));
        let fill = |a: &str| {
            a.replace("{f}", files.join(name).to_str().unwrap())
                .replace("{out}", out.to_str().unwrap())
                .replace("{scene}", files.join("good_scene.npz").to_str().unwrap())
                .replace("{plan}", files.join("good_plan.json").to_str().unwrap())
                .replace("{photo}", files.join("good_photo.png").to_str().unwrap())
        };
        let args: Vec<String> = case["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| fill(a.as_str().unwrap()))
            .collect();
        let r = Command::new(env!("CARGO_BIN_EXE_ld-cli"))
            .args(&args)
            .env("LD_PYTHON", &python)
            .env("RUST_BACKTRACE", "1")
            .output()
            .expect("ld-cli runs");
        let stderr = String::from_utf8_lossy(&r.stderr);
        let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
        let mut problems = Vec::new();
        if r.status.code() != Some(2) {
            problems.push(format!("exit {:?}", r.status.code()));
        }
        if lines.len() != 1 {
            problems.push(format!("{} stderr lines", lines.len()));
        }
        if !stderr.contains(expect) {
            problems.push(format!("no {expect:?}"));
        }
        if stderr.contains("panicked") || stderr.contains("backtrace") {
            problems.push("a panic".into());
        }
        if out.exists() {
            problems.push(format!("{} was written", out.display()));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{name}: {} -- stderr: {}",
                problems.join(", "),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The corpus on disk is what the committed script writes (no hand-edited files drift).
#[test]
fn the_corpus_lists_every_file_it_holds() {
    let corpus = corpus_dir();
    let cases: Vec<Value> =
        serde_json::from_str(&std::fs::read_to_string(corpus.join("cases.json")).unwrap()).unwrap();
    let named: std::collections::BTreeSet<String> = cases
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect();
    for entry in std::fs::read_dir(corpus.join("files")).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        assert!(
            name.starts_with("good_") || named.contains(&name),
            "{name} is in the corpus but no case reads it"
        );
    }
}
