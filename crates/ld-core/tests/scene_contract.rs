//! Contract 1: a valid scene round-trips, and each broken rule is an error naming the key.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use ld_core::scene::{
    Dim, KeyArray, MetaJson, SCENE_KEYS, SCENE_VERSION, Scene, SceneArrays, SceneKey, Segment,
};
use ld_core::synthetic;
use ndarray::{ArrayD, IxDyn};
use ndarray_npy::{NpzReader, NpzWriter, ReadableElement, WritableElement};

/// One array of a hand-made archive.
enum Arr {
    I32(Vec<usize>, Vec<i32>),
    U8(Vec<usize>, Vec<u8>),
    F32(Vec<usize>, Vec<f32>),
    F64(Vec<usize>, Vec<f64>),
}

fn put<T: WritableElement>(
    npz: &mut NpzWriter<std::fs::File>,
    key: &str,
    dims: &[usize],
    v: Vec<T>,
) {
    npz.add_array(key, &ArrayD::from_shape_vec(IxDyn(dims), v).unwrap())
        .unwrap();
}

/// The arrays of a valid 8×6 scene with two segments.
fn valid() -> Vec<(&'static str, Arr)> {
    let (h, w) = (6, 8);
    let pan: Vec<i32> = (0..h * w).map(|i| if i % w < 4 { 1 } else { 2 }).collect();
    let meta = br#"{"backend":"test"}"#.to_vec();
    vec![
        ("version", Arr::I32(vec![], vec![1])),
        (
            "image",
            Arr::U8(
                vec![h, w, 3],
                (0..h * w * 3).map(|i| (i % 251) as u8).collect(),
            ),
        ),
        (
            "depth",
            Arr::F32(
                vec![h, w],
                (0..h * w).map(|i| i as f32 / (h * w) as f32).collect(),
            ),
        ),
        ("panoptic", Arr::I32(vec![h, w], pan)),
        ("segment_id", Arr::I32(vec![2], vec![1, 2])),
        ("segment_isthing", Arr::U8(vec![2], vec![1, 0])),
        ("segment_category", Arr::I32(vec![2], vec![1, -1])),
        ("segment_score", Arr::F32(vec![2], vec![0.9, 1.0])),
        ("meta_json", Arr::U8(vec![meta.len()], meta)),
    ]
}

fn write(path: &Path, arrays: Vec<(&'static str, Arr)>) {
    let mut npz = NpzWriter::new(std::fs::File::create(path).unwrap());
    for (k, a) in arrays {
        match a {
            Arr::I32(d, v) => put(&mut npz, k, &d, v),
            Arr::U8(d, v) => put(&mut npz, k, &d, v),
            Arr::F32(d, v) => put(&mut npz, k, &d, v),
            Arr::F64(d, v) => put(&mut npz, k, &d, v),
        }
    }
    npz.finish().unwrap();
}

/// Replaces (or with `None` removes) one key of the valid scene and returns the read error.
fn error_with(key: &'static str, replacement: Option<Arr>) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.npz");
    let mut arrays: Vec<_> = valid().into_iter().filter(|(k, _)| *k != key).collect();
    if let Some(a) = replacement {
        arrays.push((key, a));
    }
    write(&path, arrays);
    match Scene::read_npz(&path) {
        Ok(_) => panic!("a scene with a broken '{key}' was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn valid_hand_made_scene_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.npz");
    write(&path, valid());
    let s = Scene::read_npz(&path).unwrap();
    assert_eq!((s.width_px, s.height_px, s.segments.len()), (8, 6, 2));
    assert!(s.segments[0].is_thing && !s.segments[1].is_thing);
    assert_eq!(s.meta["backend"], "test");
}

#[test]
fn synthetic_scene_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.npz");
    let s = synthetic::scene(40, 30);
    s.write_npz(&path).unwrap();
    let r = Scene::read_npz(&path).unwrap();
    assert_eq!(
        (r.image, r.depth, r.panoptic, r.segments),
        (s.image, s.depth, s.panoptic, s.segments)
    );
}

#[test]
fn each_broken_rule_names_its_key() {
    let (h, w) = (6, 8);
    let cases: Vec<(&'static str, Option<Arr>, &str)> = vec![
        ("version", None, "missing key 'version'"),
        (
            "version",
            Some(Arr::I32(vec![], vec![2])),
            "'version' must be 1",
        ),
        ("image", None, "missing key 'image'"),
        (
            "image",
            Some(Arr::F32(vec![h, w, 3], vec![0.0; h * w * 3])),
            "'image' must have dtype uint8",
        ),
        (
            "image",
            Some(Arr::U8(vec![h, w], vec![0; h * w])),
            "'image' must have shape (H,W,3)",
        ),
        (
            "image",
            Some(Arr::U8(vec![h, w, 4], vec![0; h * w * 4])),
            "'image' must have shape (H,W,3)",
        ),
        (
            "depth",
            Some(Arr::F64(vec![h, w], vec![0.5; h * w])),
            "'depth' must have dtype float32",
        ),
        (
            "depth",
            Some(Arr::F32(vec![h, w + 1], vec![0.5; h * (w + 1)])),
            "'depth' must have shape (H,W)",
        ),
        (
            "depth",
            Some(Arr::F32(
                vec![h, w],
                [vec![f32::NAN], vec![0.5; h * w - 1]].concat(),
            )),
            "'depth' must be finite",
        ),
        (
            "depth",
            Some(Arr::F32(
                vec![h, w],
                [vec![1.5], vec![0.5; h * w - 1]].concat(),
            )),
            "'depth' must be normalised to [0,1]",
        ),
        (
            "panoptic",
            Some(Arr::I32(vec![h, w], [vec![7], vec![1; h * w - 1]].concat())),
            "'panoptic' holds id 7",
        ),
        (
            "panoptic",
            Some(Arr::U8(vec![h, w], vec![1; h * w])),
            "'panoptic' must have dtype int32",
        ),
        (
            "segment_id",
            Some(Arr::I32(vec![2], vec![1, 1])),
            "'segment_id' ids must be unique",
        ),
        (
            "segment_id",
            Some(Arr::I32(vec![2], vec![0, 2])),
            "'segment_id' ids must be > 0",
        ),
        (
            "segment_isthing",
            Some(Arr::U8(vec![3], vec![1, 0, 0])),
            "'segment_isthing' must have shape (S,)",
        ),
        (
            "segment_isthing",
            Some(Arr::U8(vec![2], vec![2, 0])),
            "'segment_isthing' must be 0 or 1",
        ),
        (
            "segment_category",
            Some(Arr::I32(vec![2], vec![-5, 1])),
            "'segment_category' must be a category id",
        ),
        (
            "segment_score",
            Some(Arr::F32(vec![2], vec![1.5, 1.0])),
            "'segment_score' must be in [0,1]",
        ),
        ("segment_score", None, "missing key 'segment_score'"),
        (
            "meta_json",
            Some(Arr::U8(vec![3], b"{x}".to_vec())),
            "'meta_json' must be valid JSON",
        ),
        (
            "meta_json",
            Some(Arr::U8(vec![2], vec![0xff, 0xfe])),
            "'meta_json' must be UTF-8",
        ),
    ];
    for (key, replacement, expected) in cases {
        let msg = error_with(key, replacement);
        assert!(
            msg.contains(expected),
            "breaking '{key}': expected «{expected}» in «{msg}»"
        );
        assert!(!msg.contains('\n'), "one line: {msg}");
    }
}

#[test]
fn missing_and_non_npz_files_are_unreadable() {
    let dir = tempfile::tempdir().unwrap();
    let missing = Scene::read_npz(&dir.path().join("nope.npz"))
        .unwrap_err()
        .to_string();
    assert!(missing.contains("cannot read scene"), "{missing}");
    let junk = dir.path().join("junk.npz");
    std::fs::write(&junk, b"this is not a zip archive").unwrap();
    let msg = Scene::read_npz(&junk).unwrap_err().to_string();
    assert!(msg.contains("not an npz archive"), "{msg}");
}

/// The shape of `key` in an archive `write_npz` wrote, read as the table's dtype.
fn stored_shape(npz: &mut NpzReader<std::fs::File>, key: &SceneKey) -> Vec<usize> {
    fn read<T: ReadableElement>(npz: &mut NpzReader<std::fs::File>, name: &str) -> Vec<usize> {
        let a: ArrayD<T> = npz
            .by_name(name)
            .unwrap_or_else(|e| panic!("'{name}' as its table dtype: {e}"));
        a.shape().to_vec()
    }
    match key.dtype {
        "uint8" => read::<u8>(npz, key.name),
        "int32" => read::<i32>(npz, key.name),
        "float32" => read::<f32>(npz, key.name),
        other => panic!("'{}': dtype {other} is not one contract 1 uses", key.name),
    }
}

#[test]
fn the_key_table_describes_what_the_writer_writes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.npz");
    let scene = synthetic::scene(12, 9);
    scene.write_npz(&path).unwrap();
    let mut npz = NpzReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let mut names = npz.names().unwrap();
    names.sort();
    let mut keys: Vec<String> = SCENE_KEYS.iter().map(|k| k.name.to_string()).collect();
    keys.sort();
    assert_eq!(names, keys, "the archive holds exactly the table's keys");
    let meta_len = serde_json::to_vec(&scene.meta).unwrap().len();
    for key in &SCENE_KEYS {
        let want: Vec<usize> = key
            .shape
            .iter()
            .map(|d| match d {
                Dim::Height => 9,
                Dim::Width => 12,
                Dim::Segments => 3,
                Dim::Bytes => meta_len,
                Dim::Fixed(n) => *n,
            })
            .collect();
        assert_eq!(stored_shape(&mut npz, key), want, "{}", key.name);
    }
    assert_eq!(SceneKey::IMAGE.shape_text(), "(H,W,3)");
    assert_eq!(SceneKey::SEGMENT_ID.shape_text(), "(S,)");
    assert_eq!(SceneKey::VERSION.shape_text(), "()");
}

/// A change that breaks one rule of the arrays.
type Breaks = fn(&mut SceneArrays);

/// The arrays of the synthetic scene, as a caller would hand them to `from_arrays`.
fn arrays_of(scene: &Scene) -> SceneArrays {
    let (h, w) = (scene.height_px, scene.width_px);
    let column = |f: fn(&Segment) -> i32| scene.segments.iter().map(f).collect::<Vec<_>>();
    SceneArrays {
        version: KeyArray::scalar(SCENE_VERSION),
        image: KeyArray {
            shape: vec![h, w, 3],
            data: scene.image.clone(),
        },
        depth: KeyArray {
            shape: vec![h, w],
            data: scene.depth.clone(),
        },
        panoptic: KeyArray {
            shape: vec![h, w],
            data: scene.panoptic.clone(),
        },
        segment_id: KeyArray::vector(column(|s| s.id)),
        segment_isthing: KeyArray::vector(
            scene
                .segments
                .iter()
                .map(|s| u8::from(s.is_thing))
                .collect(),
        ),
        segment_category: None,
        segment_score: None,
        meta_json: MetaJson::Value(scene.meta.clone()),
    }
}

#[test]
fn from_arrays_fills_missing_categories_and_scores_and_checks_like_the_reader() {
    let scene = synthetic::scene(12, 9);
    let built = Scene::from_arrays(arrays_of(&scene)).unwrap();
    assert_eq!(
        (built.image, built.panoptic),
        (scene.image.clone(), scene.panoptic.clone())
    );
    for s in &built.segments {
        assert_eq!(
            (s.category, s.score),
            (Segment::NO_CATEGORY, Segment::NO_SCORE)
        );
    }

    let err = |change: Breaks| {
        let mut a = arrays_of(&scene);
        change(&mut a);
        Scene::from_arrays(a).unwrap_err().to_string()
    };
    let cases: Vec<(Breaks, &str)> = vec![
        (|a| a.version = KeyArray::scalar(2), "'version' must be 1"),
        (
            |a| a.version = KeyArray::vector(vec![1]),
            "'version' must be a scalar",
        ),
        (
            |a| {
                a.image = KeyArray {
                    shape: vec![9, 12, 4],
                    data: vec![0; 432],
                }
            },
            "'image' must have shape (H,W,3), got [9, 12, 4]",
        ),
        (
            |a| {
                a.depth.data.pop();
            },
            "'depth' holds 107 values, not the 108 of its shape [9, 12]",
        ),
        (
            |a| {
                a.image = KeyArray {
                    shape: vec![0, 12, 3],
                    data: vec![],
                }
            },
            "'image' must have shape (H,W,3) with H,W >= 1",
        ),
        (
            |a| a.depth.shape = vec![12, 9],
            "'depth' must have shape (H,W) = (9,12) like image, got [12, 9]",
        ),
        (
            |a| a.panoptic.shape = vec![108],
            "'panoptic' must have shape (H,W) = (9,12) like image",
        ),
        (
            |a| a.segment_id.shape = vec![3, 1],
            "'segment_id' must have shape (S,), got [3, 1]",
        ),
        (
            |a| a.segment_isthing = KeyArray::vector(vec![1, 0]),
            "'segment_isthing' must have shape (S,) = (3,) like segment_id, got [2]",
        ),
        (
            |a| a.segment_score = Some(KeyArray::vector(vec![1.0; 4])),
            "'segment_score' must have shape (S,) = (3,) like segment_id",
        ),
        (
            |a| a.segment_isthing = KeyArray::vector(vec![1, 0, 3]),
            "'segment_isthing' must be 0 or 1, found 3 at index 2",
        ),
        (
            |a| a.meta_json = MetaJson::Bytes(KeyArray::vector(b"[1]".to_vec())),
            "'meta_json' must be a JSON object",
        ),
        (
            |a| {
                a.meta_json = MetaJson::Bytes(KeyArray {
                    shape: vec![1, 2],
                    data: b"{}".to_vec(),
                })
            },
            "'meta_json' must have shape (B,)",
        ),
    ];
    for (change, expected) in cases {
        let msg = err(change);
        assert!(msg.contains(expected), "expected «{expected}» in «{msg}»");
    }
}
