//! The face onset through the real `ld-cli` binary, with a fake face detector (a shell script
//! given as `--python` that answers `face detect -` as the sidecar does: frames on stdin, one
//! JSON line per frame): the onset is the start of the last run of finds, a box counts from
//! IoU 0.3 with the photo's face, a photo without a face and a missing detector say so, a
//! detector that dies, stops early or answers out of turn is a sidecar fault (exit 3, one
//! line), and `compare` has a face onset per order from one detector process.
//! (The real detector is tested in py/tests/test_face*.py.)

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::sidecar::fake_interpreter;
use common::{ld_cli, s, scene_file};

/// The photo's face in the fake's answers.
const FACE: &str = "[10.0, 10.0, 40.0, 40.0, 0.9]";

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}; stderr: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A fake `face detect -`: reads 96 x 80 frames from stdin (an 8-byte header of width and
/// height, little-endian u32, then the RGB bytes), checking each header, and runs `answer`
/// after each frame with `$i` the frame's place in its evaluation (0 the photo, 1 to 100 the
/// partial paintings: evaluations come 101 frames each) and `$g` its place in the stream;
/// prints the summary at the end of the stream, and appends the frames it read to
/// `fake-python.frames` (a line per process).
fn streaming(dir: &Path, answer: &str) -> PathBuf {
    fake_interpreter(
        dir,
        &format!(
            "#!/bin/sh\n[ \"$3 $4 $5\" = \"face detect -\" ] || exit 3\ng=0\n\
             while :; do\n\
               hdr=$(head -c 8 | od -An -tu4 --endian=little)\n\
               [ -z \"$hdr\" ] && break\n\
               set -- $hdr\n\
               [ \"$1 $2\" = \"96 80\" ] || {{ echo \"bad frame $1 x $2\" >&2; exit 3; }}\n\
               head -c 23040 > /dev/null\n\
               i=$((g % 101))\n\
               {answer}\n\
               g=$((g + 1))\n\
             done\n\
             echo $g >> \"$0.frames\"\n\
             echo \"{{\\\"ok\\\": true, \\\"images\\\": $g}}\"\n"
        ),
    )
}

/// A fake detector ([`streaming`]) that answers `photo` for the photo and, for painting i,
/// `face` when `found` (a shell test on `$i`) holds, else no face.
fn detector(dir: &Path, photo: &str, found: &str, face: &str) -> PathBuf {
    streaming(
        dir,
        &format!(
            "if [ $i -eq 0 ]; then echo '{{\"image\": '$g', \"faces\": [{photo}]}}'; \
             elif {found}; then echo '{{\"image\": '$g', \"faces\": [{face}]}}'; \
             else echo '{{\"image\": '$g', \"faces\": []}}'; fi"
        ),
    )
}

/// A 400-stroke plan of the synthetic 96 x 80 scene: (plan, scene).
fn planned(dir: &Path) -> (PathBuf, PathBuf) {
    let scene = scene_file(dir, 96, 80);
    let out = dir.join("p");
    let o = ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "-n",
        "400",
        "-k",
        "4",
        "--no-gif",
        "-o",
        s(&out),
    ]);
    ok(&o);
    (out.join("plan.mcap"), scene)
}

fn eval_json(plan: &Path, scene: &Path, python: &Path) -> serde_json::Value {
    let o = ld_cli(&[
        "eval",
        s(plan),
        "--scene",
        s(scene),
        "--python",
        s(python),
        "--json",
    ]);
    ok(&o);
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_onset_is_where_the_face_is_found_at_every_later_point() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    // Found at 10-20 %, lost, found again from 31 % to the end.
    let found = "[ $i -ge 10 ] && [ $i -le 20 ] || [ $i -ge 31 ]";
    let python = detector(dir.path(), FACE, found, FACE);
    let e = eval_json(&plan, &scene, &python);
    let face = &e["face"];
    assert_eq!(face["status"], "measured", "{face}");
    assert_eq!(face["face_onset"], 0.31);
    assert_eq!(face["found_at_end"], true);
    assert_eq!(face["iou_min"], 0.3);
    assert_eq!(face["photo_face"]["x1"], 40.0);
    let points = face["points"].as_array().unwrap();
    assert_eq!(points.len(), 100);
    assert_eq!(points[0]["strokes"], 4);
    assert_eq!(points[99]["strokes"], 400);
    assert_eq!(points[14]["found"], true);
    assert_eq!(points[24]["found"], false);
    // The readable summary says it in a sentence.
    let o = ld_cli(&[
        "eval",
        s(&plan),
        "--scene",
        s(&scene),
        "--python",
        s(&python),
    ]);
    ok(&o);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("face onset 0.31"), "{text}");
}

#[test]
fn a_box_counts_from_iou_0_3_with_the_photos_face() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    // 30 x 30 boxes shifted right: by 16 px IoU = 14 / 46 = 0.304, by 17 px 13 / 47 = 0.277.
    let just_in = detector(dir.path(), FACE, "true", "[26.0, 10.0, 56.0, 40.0, 0.8]");
    let e = eval_json(&plan, &scene, &just_in);
    assert_eq!(e["face"]["face_onset"], 0.01, "{}", e["face"]);
    let just_out = detector(dir.path(), FACE, "true", "[27.0, 10.0, 57.0, 40.0, 0.8]");
    let e = eval_json(&plan, &scene, &just_out);
    assert_eq!(e["face"]["status"], "measured");
    assert!(e["face"]["face_onset"].is_null(), "{}", e["face"]);
    assert_eq!(e["face"]["found_at_end"], false);
}

#[test]
fn a_photo_without_a_face_says_so_and_is_not_zero() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    let python = detector(dir.path(), "", "true", FACE);
    let e = eval_json(&plan, &scene, &python);
    assert_eq!(e["face"]["status"], "no face in the photo");
    assert!(e["face"]["face_onset"].is_null());
    assert!(e["face"]["found_at_end"].is_null());
    let o = ld_cli(&[
        "eval",
        s(&plan),
        "--scene",
        s(&scene),
        "--python",
        s(&python),
    ]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("face onset none: no face in the photo"));
}

#[test]
fn no_detector_is_reported_as_such() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    // The sidecar's answer when the model is not fetched: exit 1 and one line naming the fix.
    let missing = fake_interpreter(
        dir.path(),
        "#!/bin/sh\necho 'ldcore.perception: error: no face detector weights: run `python -m ldcore.perception models fetch face` (needs internet)' >&2\nexit 1\n",
    );
    let e = eval_json(&plan, &scene, &missing);
    assert_eq!(e["face"]["status"], "no detector", "{}", e["face"]);
    assert!(e["face"]["face_onset"].is_null());
    let why = e["face"]["why"].as_str().unwrap();
    assert!(why.contains("models fetch face"), "{why}");
    // No interpreter at all.
    let e = eval_json(&plan, &scene, &dir.path().join("no-such-python"));
    assert_eq!(e["face"]["status"], "no detector");
    assert!(
        e["face"]["why"]
            .as_str()
            .unwrap()
            .contains("no-such-python")
    );
    let o = ld_cli(&[
        "eval",
        s(&plan),
        "--scene",
        s(&scene),
        "--python",
        s(&missing),
    ]);
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("face onset not measured: no detector"));
    // --no-face does not run it.
    let o = ld_cli(&[
        "eval",
        s(&plan),
        "--scene",
        s(&scene),
        "--no-face",
        "--json",
    ]);
    ok(&o);
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(e["face"]["status"], "not measured");
}

#[test]
fn a_detector_that_prints_garbage_is_a_sidecar_fault() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    let python = fake_interpreter(
        dir.path(),
        "#!/bin/sh\necho '{\"image\": 0, \"faces\": [[1, 2]]}'\necho '{\"ok\": true}'\n",
    );
    let err = sidecar_fault(&plan, &scene, &python);
    assert!(err.contains("bad box"), "{err}");
}

/// `ld-cli eval` with `python` as the detector: exit 3, and the one stderr line.
fn sidecar_fault(plan: &Path, scene: &Path, python: &Path) -> String {
    let o = ld_cli(&["eval", s(plan), "--scene", s(scene), "--python", s(python)]);
    let err = String::from_utf8_lossy(&o.stderr).trim().to_string();
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.lines().count() == 1 && err.contains("perception sidecar"),
        "{err}"
    );
    err
}

#[test]
fn a_detector_that_dies_stops_early_or_answers_out_of_turn_is_a_sidecar_fault() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    let answer = r#"echo '{"image": '$g', "faces": []}'"#;
    // Killed by a signal after ten frames.
    let dies = streaming(
        dir.path(),
        &format!("[ $g -eq 10 ] && kill -9 $$\n{answer}"),
    );
    let err = sidecar_fault(&plan, &scene, &dies);
    assert!(err.contains("crashed"), "{err}");
    // Exits cleanly after fifty answers.
    let stops = streaming(
        dir.path(),
        &format!("[ $g -eq 50 ] && {{ echo '{{\"ok\": true}}'; exit 0; }}\n{answer}"),
    );
    let err = sidecar_fault(&plan, &scene, &stops);
    assert!(err.contains("answered for 50 of 101 images"), "{err}");
    // Skips an image.
    let skips = streaming(
        dir.path(),
        r#"[ $g -eq 7 ] && g=8
echo '{"image": '$g', "faces": []}'"#,
    );
    let err = sidecar_fault(&plan, &scene, &skips);
    assert!(err.contains("answered for image 8 where image 7"), "{err}");
    // Fails with its own error code.
    let fails = streaming(dir.path(), "echo 'Traceback: boom' >&2; exit 4");
    let err = sidecar_fault(&plan, &scene, &fails);
    assert!(err.contains("exit code 4") && err.contains("boom"), "{err}");
    // Answers every frame but prints no summary.
    let silent = streaming(dir.path(), &format!("{answer}\n[ $g -eq 100 ] && exit 0"));
    let err = sidecar_fault(&plan, &scene, &silent);
    assert!(err.contains("no JSON summary"), "{err}");
}

#[test]
fn subject_and_background_mae_are_in_eval() {
    let dir = tempfile::tempdir().unwrap();
    let (plan, scene) = planned(dir.path());
    let o = ld_cli(&[
        "eval",
        s(&plan),
        "--scene",
        s(&scene),
        "--no-face",
        "--json",
    ]);
    ok(&o);
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let subject = e["subject_mae"].as_f64().unwrap();
    let background = e["background_mae"].as_f64().unwrap();
    assert!(subject > 0.0 && background > 0.0);
    assert_eq!(e["subject_background"]["subject_mae"], subject);
    assert_eq!(
        e["subject_background"]["points"].as_array().unwrap().len(),
        6
    );
    assert_eq!(
        e["subject_background"]["points"][5]["subject_mae"],
        e["progress_things"]["points"][5]["mae"]
    );
    // The whole-canvas MAE lies between the two.
    let all = e["final_mae"].as_f64().unwrap();
    assert!(subject.min(background) <= all && all <= subject.max(background));
}

#[test]
fn compare_has_a_face_onset_per_order() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 96, 80);
    let python = detector(dir.path(), FACE, "[ $i -ge 40 ]", FACE);
    let out = dir.path().join("cmp");
    let o = ld_cli(&[
        "compare",
        s(&scene),
        "-n",
        "300",
        "-k",
        "4",
        "--python",
        s(&python),
        "-o",
        s(&out),
        "--json",
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    for r in rows {
        assert_eq!(r["face_onset"], 0.4, "{r}");
        assert_eq!(r["face"], "0.40");
        assert!(r["subject_mae"].is_number() && r["background_mae"].is_number());
    }
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        md.contains("| face onset |") && md.contains("| 0.40 |"),
        "{md}"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("compare.json")).unwrap()).unwrap();
    assert_eq!(json["evaluations"]["random"]["face"]["face_onset"], 0.4);
    // One detector process saw every order's photo and 100 paintings.
    let frames = std::fs::read_to_string(python.with_extension("frames")).unwrap();
    assert_eq!(frames, "606\n");
    assert!(out.join("progress.png").is_file());
    // Without a detector every order says so.
    let out2 = dir.path().join("cmp2");
    let o = ld_cli(&[
        "compare",
        s(&scene),
        "-n",
        "300",
        "-k",
        "4",
        "--python",
        s(&dir.path().join("no-such-python")),
        "-o",
        s(&out2),
        "--json",
    ]);
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(
        v["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["face"] == "no detector")
    );
}
