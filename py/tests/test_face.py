"""The face detector (BlazeFace short range run by cv2.dnn) and ``face detect``: a face where
the astronaut's face is, none on photos without one, one JSON line per image of a stack or of
frames streamed on stdin (the same answers), and a missing model that names
``models fetch face``."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from ldcore.perception import face


def cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ldcore.perception", *args],
        capture_output=True,
        text=True,
        env=dict(os.environ, **(env or {})),
        timeout=300,
    )


def test_the_model_is_blazeface_and_has_896_anchors(face_model):
    assert face_model.name == "face_detection_short_range.tflite"
    assert face_model.stat().st_size == 229_714
    a = face.anchors()
    assert a.shape == (896, 2)
    # Stride 8 first (16 x 16 cells, 2 anchors each), then stride 16 (8 x 8, 6 each).
    assert tuple(a[0]) == (0.5 / 16, 0.5 / 16) and tuple(a[1]) == tuple(a[0])
    assert tuple(a[2]) == (1.5 / 16, 0.5 / 16)
    assert tuple(a[512]) == (0.5 / 8, 0.5 / 8) and tuple(a[517]) == tuple(a[512])
    assert tuple(a[-1]) == (7.5 / 8, 7.5 / 8)


def test_the_astronauts_face_is_found_where_it_is(astronaut, face_model):
    faces = face.detect_faces(astronaut, face_model)
    assert len(faces) == 1
    x0, y0, x1, y1, score = faces[0]
    # Checked by hand: her face spans about x 180..270, y 80..175 of the 512 px photo.
    assert 165 < x0 < 195 and 255 < x1 < 285, faces
    assert 65 < y0 < 95 and 160 < y1 < 190, faces
    assert score > 0.8


def test_the_face_is_found_in_a_letterboxed_copy_at_the_same_place(astronaut, face_model):
    wide = np.full((512, 600, 3), 128, np.uint8)  # the face stays > 12 % of the width
    wide[:, 60:572] = astronaut
    (x0, y0, x1, y1, _), *rest = face.detect_faces(wide, face_model)
    assert not rest
    assert abs(x0 - 60 - 178) < 12 and abs(x1 - 60 - 272) < 12
    assert abs(y0 - 81) < 12 and abs(y1 - 175) < 12


def test_no_face_on_photos_without_one(coffee, face_model):
    from skimage import data

    assert face.detect_faces(coffee, face_model) == []
    assert face.detect_faces(data.chelsea(), face_model) == []
    assert face.detect_faces(np.full((64, 80, 3), 255, np.uint8), face_model) == []


def test_weighted_nms_merges_overlaps_with_the_top_score():
    boxes = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [50, 50, 60, 60]], float)
    scores = np.array([0.6, 0.9, 0.7])
    out = face.weighted_nms(boxes, scores)
    assert [s for _, s in out] == [0.9, 0.7]
    np.testing.assert_allclose(out[0][0], [0.6, 0, 10.6, 10])  # (0.9 * 1 + 0.6 * 0) / 1.5
    np.testing.assert_allclose(out[1][0], [50, 50, 60, 60])


def test_face_detect_prints_one_json_line_per_image_of_a_stack(tmp_path, astronaut, coffee):
    cup = np.full_like(astronaut, 255)
    cup[:400] = coffee[:, :512]  # coffee is 400 x 600
    stack = np.stack([astronaut, cup, astronaut[:, ::-1]])
    np.save(tmp_path / "frames.npy", stack)
    r = cli("face", "detect", str(tmp_path / "frames.npy"))
    assert r.returncode == 0, r.stderr
    lines = [json.loads(ln) for ln in r.stdout.splitlines()]
    assert [ln.get("image") for ln in lines[:3]] == [0, 1, 2]
    assert lines[-1] == {"ok": True, "images": 3}
    assert len(lines[0]["faces"]) == 1 and lines[1]["faces"] == []
    mirrored = lines[2]["faces"][0]
    assert abs((512 - mirrored[2]) - lines[0]["faces"][0][0]) < 12


def _frames(*images: np.ndarray) -> bytes:
    return b"".join(
        face.FRAME_HEADER.pack(im.shape[1], im.shape[0]) + np.ascontiguousarray(im).tobytes()
        for im in images
    )


def _detect_stdin(data: bytes) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "ldcore.perception", "face", "detect", "-"],
        input=data,
        capture_output=True,
        timeout=300,
    )


def test_frames_on_stdin_get_the_answers_of_the_same_stack(tmp_path, astronaut, coffee):
    cup = np.full_like(astronaut, 255)
    cup[:400] = coffee[:, :512]
    mirrored = np.ascontiguousarray(astronaut[:, ::-1])
    # A frame of another size between two of the same size: the reused buffer is resized.
    small = np.ascontiguousarray(astronaut[::2, ::2])
    np.save(tmp_path / "frames.npy", np.stack([astronaut, cup, mirrored]))
    r = cli("face", "detect", str(tmp_path / "frames.npy"))
    assert r.returncode == 0, r.stderr
    stacked = [json.loads(ln) for ln in r.stdout.splitlines()]
    s = _detect_stdin(_frames(astronaut, cup, small, mirrored))
    assert s.returncode == 0, s.stderr
    streamed = [json.loads(ln) for ln in s.stdout.decode().splitlines()]
    assert streamed[-1] == {"ok": True, "images": 4}
    assert [ln["image"] for ln in streamed[:4]] == [0, 1, 2, 3]
    assert [ln["faces"] for ln in streamed[:2]] == [ln["faces"] for ln in stacked[:2]]
    assert streamed[3]["faces"] == stacked[2]["faces"]
    assert streamed[0]["faces"] and not streamed[1]["faces"]
    (x0, _, x1, _, _) = streamed[2]["faces"][0]  # the half-size copy: the face at half the px
    assert (
        abs(x0 - streamed[0]["faces"][0][0] / 2) < 6
        and abs(x1 - streamed[0]["faces"][0][2] / 2) < 6
    )


def test_a_cut_or_empty_frame_stream_is_bad_input(astronaut):
    whole = _frames(astronaut)
    for data, what in (
        (whole[:-1], "inside frame 0"),
        (whole + whole[:5], "inside frame 1's header"),
        (face.FRAME_HEADER.pack(0, 5), "frame 0 is 0 x 5 px"),
    ):
        r = _detect_stdin(data)
        err = r.stderr.decode().strip()
        assert r.returncode == 2 and what in err and "\n" not in err, (what, err)
    empty = _detect_stdin(b"")
    assert empty.returncode == 0 and json.loads(empty.stdout) == {"ok": True, "images": 0}


def test_read_frames_fills_one_buffer(astronaut):
    import io

    frames = list(np.copy(f) for f in face.read_frames(io.BytesIO(_frames(astronaut, astronaut))))
    assert len(frames) == 2 and all((f == astronaut).all() for f in frames)
    it = face.read_frames(io.BytesIO(_frames(astronaut, astronaut[:, ::-1].copy())))
    first = next(it)
    second = next(it)
    assert first.base is second.base  # the same buffer, refilled


def test_a_missing_model_names_the_fetch_in_one_line(tmp_path, astronaut):
    np.save(tmp_path / "frames.npy", astronaut[None])
    env = {"LD_MODELS_DIR": str(tmp_path / "none"), "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    r = cli("face", "detect", str(tmp_path / "frames.npy"), env=env)
    assert r.returncode == 1
    assert "\n" not in r.stderr.strip()
    assert "models fetch face" in r.stderr
    assert r.stdout == ""


def test_a_stack_of_the_wrong_shape_is_bad_input(tmp_path):
    np.save(tmp_path / "bad.npy", np.zeros((4, 4), np.float32))
    r = cli("face", "detect", str(tmp_path / "bad.npy"))
    assert r.returncode == 2 and "N x H x W x 3 uint8" in r.stderr


def test_face_is_in_the_registry_and_listed(face_model):
    from ldcore.perception import registry

    assert registry.BY_NAME["face"].source.endswith(registry.FACE_MEMBER)
    loc = registry.locate("face", None, face_model.parent.parent)
    assert loc is not None and loc.path == Path(face_model)
    r = cli("models", "list", "--json", "--models-dir", str(face_model.parent.parent))
    row = next(m for m in json.loads(r.stdout)["models"] if m["name"] == "face")
    assert row["present"] is True
