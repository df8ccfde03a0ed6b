//! Runs the real `ld-cli` binary: `--palette-weights` switches the palette between the
//! subject-weighted k-means (the default, recorded in the plan) and the paper's plain one
//! (recorded as nothing: the plan of plain k-means).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{ld_cli, s, scene_file};

#[test]
fn palette_weights_switch_between_subject_and_plain_k_means() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_file(dir.path(), 90, 70);
    let run = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "plan",
            "--scene",
            s(&scene),
            "-n",
            "300",
            "-k",
            "6",
            "-o",
            s(&out),
            "--json",
            "--no-gif",
        ];
        args.extend(extra);
        let o = ld_cli(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(out.join("plan.json")).unwrap();
        let plan: serde_json::Value = serde_json::from_str(&text).unwrap();
        plan["meta"].clone()
    };
    let default = run("default", &[]);
    let subject = run("subject", &["--palette-weights", "subject"]);
    let plain = run("plain", &["--palette-weights", "plain"]);
    assert_eq!(default, subject, "subject is the default");
    assert_eq!(subject["parameters"]["palette_weights"], "subject");
    assert!(
        plain["parameters"].get("palette_weights").is_none(),
        "plain k-means records no key: {}",
        plain["parameters"]
    );
    assert_ne!(
        subject["palette"], plain["palette"],
        "the scene's thing changes the palette"
    );

    let o = ld_cli(&[
        "plan",
        "--scene",
        s(&scene),
        "--palette-weights",
        "loud",
        "-o",
        s(&dir.path().join("bad")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("palette weights"));
}
