#!/usr/bin/env python3
"""Writes the hostile-input corpus: tests/corpus/files/* and tests/corpus/cases.json.

Standard library only, deterministic (fixed zip timestamps, no randomness): running it again
gives the same bytes. Each case is one malformed input (or argument) and the ld-cli command
that reads it; crates/ld-cli/tests/corpus.rs runs every case through the real binary and
expects exit code 2, one line on stderr containing `expect`, no panic, no output.

Placeholders in `args`: {f} the case's file, {out} a fresh output folder, {scene} the valid
scene files/good_scene.npz, {plan} the valid files/good_plan.json, {photo} the valid
files/good_photo.png.
"""

import json
import struct
import zipfile
import zlib
from pathlib import Path

HERE = Path(__file__).resolve().parent
FILES = HERE / "files"
H = W = 16


def npy(descr, shape, data, version=1, header_len=None):
    """An .npy stream: header dict padded to 64 bytes, then `data` (bytes)."""
    shape_text = "(" + "".join(f"{d}, " for d in shape).rstrip(" ") + ")" if shape else "()"
    if len(shape) == 1:
        shape_text = f"({shape[0]},)"
    elif len(shape) > 1:
        shape_text = "(" + ", ".join(str(d) for d in shape) + ")"
    header = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}"
    lead = 10 if version == 1 else 12
    pad = 64 - (lead + len(header) + 1) % 64
    header = (header + " " * pad + "\n").encode()
    n = len(header) if header_len is None else header_len
    size = struct.pack("<H", n) if version == 1 else struct.pack("<I", n)
    return b"\x93NUMPY" + bytes([version, 0]) + size + header + data


def f32(values):
    return struct.pack(f"<{len(values)}f", *values)


def i32(values):
    return struct.pack(f"<{len(values)}i", *values)


def good_arrays():
    return {
        "version": npy("<i4", (), i32([1])),
        "image": npy("|u1", (H, W, 3), bytes((x * 7 + y * 3) % 256 for y in range(H) for x in range(W) for _ in range(3))),
        "depth": npy("<f4", (H, W), f32([0.25 + 0.5 * (y / H) for y in range(H) for _ in range(W)])),
        "panoptic": npy("<i4", (H, W), i32([1 if y < H // 2 else 2 for y in range(H) for _ in range(W)])),
        "segment_id": npy("<i4", (2,), i32([1, 2])),
        "segment_isthing": npy("|u1", (2,), bytes([0, 1])),
        "segment_category": npy("<i4", (2,), i32([-1, 1])),
        "segment_score": npy("<f4", (2,), f32([1.0, 0.9])),
        "meta_json": npy("|u1", (2,), b"{}"),
    }


def npz(arrays):
    path = FILES / "_tmp.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in arrays.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            z.writestr(info, data)
    data = path.read_bytes()
    path.unlink()
    return data


def scene(**changes):
    arrays = good_arrays()
    for k, v in changes.items():
        if v is None:
            del arrays[k]
        else:
            arrays[k] = v
    return npz(arrays)


def png(width, height, raw=None, truncate=None):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    if raw is None:
        raw = b"".join(b"\x00" + bytes([90, 120, 200]) * width for _ in range(height))
    body = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 9))
        + chunk(b"IEND", b"")
    )
    return body[:truncate] if truncate else body


def mcap(messages, chunk_bomb=False):
    """A minimal unchunked MCAP: header, two schemas and channels, the messages, data end,
    footer. `messages` are (topic, json-bytes)."""

    def s(text):
        b = text.encode()
        return struct.pack("<I", len(b)) + b

    def rec(op, body):
        return bytes([op]) + struct.pack("<Q", len(body)) + body

    out = b"\x89MCAP0\r\n" + rec(0x01, s("layered-depth") + s("corpus"))
    topics = {"/plan/meta": 1, "/plan/stroke": 2}
    for topic, cid in topics.items():
        out += rec(0x03, struct.pack("<H", cid) + s(topic) + s("jsonschema") + struct.pack("<I", 2) + b"{}")
        out += rec(0x04, struct.pack("<HH", cid, cid) + s(topic) + s("json") + struct.pack("<I", 0))
    if chunk_bomb:
        # A chunk that declares 1 TiB of uncompressed records and holds 8 bytes.
        body = struct.pack("<QQQI", 0, 0, 1 << 40, 0) + s("") + struct.pack("<Q", 8) + b"\x05" * 8
        out += rec(0x06, body)
    for seq, (topic, data) in enumerate(messages):
        out += rec(0x05, struct.pack("<HIQQ", topics[topic], seq, seq, seq) + data)
    out += rec(0x0F, struct.pack("<I", 0))
    out += rec(0x02, struct.pack("<QQI", 0, 0, 0))
    return out + b"\x89MCAP0\r\n"


def meta(**changes):
    m = {
        "version": 1,
        "canvas": {"width_px": W, "height_px": H},
        "palette": [[200, 10, 10], [10, 10, 200]],
        "n": 2,
        "k": 2,
        "seed": 0,
        "order": "layered",
        "parameters": {},
        "scene": {},
        "predictions": [],
    }
    m.update(changes)
    return m


def stroke(i, **changes):
    st = {"index": i, "points": [[1.0, 1.0], [8.0, 4.0]], "width_px": 3.0, "color": i % 2,
          "rgb": [200, 10, 10], "segment": 1, "frame": 0, "depth_bin": 0}
    st.update(changes)
    return st


def plan_json(m=None, strokes=None):
    return json.dumps({"meta": m or meta(), "strokes": strokes if strokes is not None else [stroke(0), stroke(1)]}).encode()


def plan_mcap(m=None, strokes=None, **kw):
    msgs = [] if m is False else [("/plan/meta", json.dumps(m or meta()).encode())]
    msgs += [("/plan/stroke", json.dumps(st).encode()) for st in (strokes or [stroke(0), stroke(1)])]
    return mcap(msgs, **kw)


GOOD_PROFILE = (HERE.parent.parent / "crates/ld-core/profiles/grbl-servo.toml").read_text()


def main():
    FILES.mkdir(exist_ok=True)
    for old in FILES.iterdir():
        old.unlink()
    files = {"good_scene.npz": scene(), "good_plan.json": plan_json(), "good_photo.png": png(32, 24)}
    cases = []

    def case(name, data, args, expect):
        if data is not None:
            files[name] = data
        cases.append({"name": name, "args": args, "expect": expect})

    plan_scene = ["plan", "--scene", "{f}", "-n", "20", "-o", "{out}"]
    good = scene()
    bad_depth = lambda vals: npy("<f4", (H, W), f32(vals))  # noqa: E731
    # scene.npz
    case("scene_not_zip.npz", b"this is not a zip archive\n", plan_scene, "not an npz archive")
    case("scene_empty.npz", b"", plan_scene, "not an npz archive")
    case("scene_truncated.npz", good[: len(good) // 2], plan_scene, "not an npz archive")
    case("scene_depth_header_bomb.npz", scene(depth=npy("<f4", (200000, 200000), b"")), plan_scene, "over the pixel budget")
    case("scene_image_header_bomb.npz", scene(image=npy("|u1", (100000, 100000, 3), b"")), plan_scene, "over the pixel budget")
    case("scene_panoptic_ndim_bomb.npz", scene(panoptic=npy("<i4", (1 << 20, 1 << 20, 1 << 20), b"")), plan_scene, "over the pixel budget")
    case("scene_npy_header_len_bomb.npz", scene(depth=npy("<f4", (H, W), b"", version=2, header_len=0xFFFFFFF0)), plan_scene, "'depth' has an .npy header of")
    case("scene_segment_bomb.npz", scene(segment_id=npy("<i4", (1 << 40,), b"")), plan_scene, "segments")
    case("scene_meta_bomb.npz", scene(meta_json=npy("|u1", (1 << 40,), b"")), plan_scene, "'meta_json' declares")
    case("scene_depth_float64.npz", scene(depth=npy("<f8", (H, W), b"\0" * 8 * H * W)), plan_scene, "must have dtype float32")
    case("scene_image_int32.npz", scene(image=npy("<i4", (H, W, 3), b"\0" * 4 * H * W * 3)), plan_scene, "'image' must have dtype uint8")
    case("scene_depth_wrong_shape.npz", scene(depth=npy("<f4", (H, W - 1), f32([0.5] * H * (W - 1)))), plan_scene, "'depth' must have shape")
    case("scene_depth_nan.npz", scene(depth=bad_depth([float("nan")] + [0.5] * (H * W - 1))), plan_scene, "must be finite")
    case("scene_depth_inf.npz", scene(depth=bad_depth([0.5] * 5 + [float("inf")] + [0.5] * (H * W - 6))), plan_scene, "must be finite")
    case("scene_depth_out_of_range.npz", scene(depth=bad_depth([1.5] * H * W)), plan_scene, "normalised to [0,1]")
    case("scene_depth_data_truncated.npz", scene(depth=npy("<f4", (H, W), f32([0.5] * 10))), plan_scene, "'depth' cannot be read")
    case("scene_depth_not_npy.npz", scene(depth=b"garbage, not an npy array"), plan_scene, "'depth' is not an .npy array")
    case("scene_missing_depth.npz", scene(depth=None), plan_scene, "missing key 'depth'")
    case("scene_missing_meta.npz", scene(meta_json=None), plan_scene, "missing key 'meta_json'")
    case("scene_unlisted_id.npz", scene(panoptic=npy("<i4", (H, W), i32([7] + [1] * (H * W - 1)))), plan_scene, "segment_id does not list")
    case("scene_segment_mismatch.npz", scene(segment_isthing=npy("|u1", (3,), bytes([0, 1, 0]))), plan_scene, "'segment_isthing' must have shape")
    case("scene_duplicate_ids.npz", scene(segment_id=npy("<i4", (2,), i32([1, 1]))), plan_scene, "must be unique")
    case("scene_isthing_2.npz", scene(segment_isthing=npy("|u1", (2,), bytes([0, 2]))), plan_scene, "must be 0 or 1")
    case("scene_score_nan.npz", scene(segment_score=npy("<f4", (2,), f32([1.0, float("nan")]))), plan_scene, "'segment_score' must be in [0,1]")
    case("scene_version_2.npz", scene(version=npy("<i4", (), i32([2]))), plan_scene, "'version' must be 1")
    case("scene_meta_not_json.npz", scene(meta_json=npy("|u1", (5,), b"{nope")), plan_scene, "must be valid JSON")
    case("scene_meta_array.npz", scene(meta_json=npy("|u1", (3,), b"[1]")), plan_scene, "must be a JSON object")
    case("scene_meta_not_utf8.npz", scene(meta_json=npy("|u1", (2,), b"\xff\xfe")), plan_scene, "must be UTF-8")
    case("scene_empty_image.npz", scene(image=npy("|u1", (0, W, 3), b"")), plan_scene, "H,W >= 1")
    # photos (checked before the sidecar runs; the test's sidecar fails loudly if reached)
    plan_photo = ["plan", "{f}", "-n", "20", "-o", "{out}"]
    case("photo_text.bin", b"just some text, not a photo\n", plan_photo, "is not an image")
    case("photo_zero_bytes.jpg", b"", plan_photo, "is empty")
    case("photo_text.jpg", b"just some text, not a photo\n", plan_photo, "is not a readable jpg image")
    case("photo_truncated.png", png(64, 48, truncate=60), plan_photo, "photo_truncated.png")
    case("photo_corrupt_idat.png", png(64, 48, raw=b"\x00" * 10), plan_photo, "truncated or corrupt")
    case("photo_1x1.png", png(1, 1), plan_photo, "at least 8 px")
    # 100000 x 100000 declared, a few hundred bytes of zlib: never inflated.
    case("photo_png_bomb.png", png(100000, 100000, raw=b"\x00" * 4096), plan_photo, "over the pixel budget")
    sof = b"\xff\xc0" + struct.pack(">HBHHB", 11, 8, 48, 64, 1) + b"\x01\x11\x00"
    case("photo_truncated.jpg", b"\xff\xd8" + sof, plan_photo, "photo_truncated.jpg")
    # cell.toml
    run_cell = ["run", "--scene", "{scene}", "-n", "20", "--cell", "{f}", "-o", "{out}"]
    case("cell_garbage.toml", b"[[[ this is not toml\n", run_cell, "cell_garbage.toml")
    case("cell_nan.toml", b"[canvas]\nwidth_mm = nan\n", run_cell, "width_mm")
    case("cell_unknown_key.toml", b"[canvas]\ncolour = 3\n", run_cell, "colour")
    case("cell_negative_length.toml", b"[pen]\nlength_mm = -5.0\n", run_cell, "length_mm")
    case("cell_zero_canvas.toml", b"[canvas]\nwidth_mm = 0.0\n", run_cell, "width_mm")
    case("cell_unreachable.toml", b"[canvas]\norigin_m = [5.0, 5.0, 0.0]\n", run_cell, "cell_unreachable.toml")
    case("cell_wrong_type.toml", b"[canvas]\nwidth_mm = \"wide\"\n", run_cell, "width_mm")
    case("cell_version_9.toml", b"version = 9\n", run_cell, "version")
    case("cell_not_utf8.toml", b"\xff\xfe[canvas]\n", run_cell, "UTF-8")
    # plan.mcap / plan.json
    run_plan = ["run", "{f}", "-o", "{out}"]
    good_mcap = plan_mcap()
    case("plan_truncated.mcap", good_mcap[: len(good_mcap) - 40], run_plan, "plan_truncated.mcap")
    case("plan_no_meta.mcap", plan_mcap(m=False), run_plan, "no /plan/meta message")
    case("plan_meta_wrong_type.mcap", plan_mcap(m=meta(palette="red")), run_plan, "/plan/meta")
    case("plan_meta_version_2.mcap", plan_mcap(m=meta(version=2)), run_plan, "not supported")
    case("plan_chunk_bomb.mcap", plan_mcap(chunk_bomb=True), run_plan, "plan_chunk_bomb.mcap")
    case("plan_stroke_garbage.mcap", mcap([("/plan/meta", json.dumps(meta()).encode()), ("/plan/stroke", b"\x00garbage")]), run_plan, "/plan/stroke")
    case("plan_not_mcap.mcap", b"\x89MCAP0\r\n" + b"\xff" * 40, run_plan, "plan_not_mcap.mcap")
    case("plan_truncated.json", plan_json()[:50], run_plan, "not a plan JSON")
    case("plan_not_json.json", b"garbage\n", run_plan, "not a plan JSON")
    case("plan_missing_meta.json", json.dumps({"strokes": []}).encode(), run_plan, "meta")
    case("plan_points_not_pairs.json", plan_json(strokes=[stroke(0, points=[[1.0, 2.0, 3.0]])]), run_plan, "not a plan JSON")
    case("plan_points_strings.json", plan_json(strokes=[stroke(0, points=[["a", "b"]])]), run_plan, "not a plan JSON")
    case("plan_colour_beyond_palette.json", plan_json(strokes=[stroke(0, color=9)]), run_plan, "colour 9 of a 2-colour palette")
    case("plan_wrong_types.json", plan_json(strokes=[stroke(0, width_px="wide")]), run_plan, "not a plan JSON")
    case("plan_version_2.json", plan_json(m=meta(version=2)), run_plan, "version 2 is not supported")
    case("plan_no_points.json", plan_json(strokes=[stroke(0, points=[])]), run_plan, "has no points")
    case("plan_outside_canvas.json", plan_json(strokes=[stroke(0, points=[[1.0, 99.0]])]), run_plan, "outside the")
    case("plan_bad_index.json", plan_json(strokes=[stroke(0), stroke(5)]), run_plan, "stroke 1 has index 5")
    case("plan_canvas_bomb.json", plan_json(m=meta(canvas={"width_px": 100000, "height_px": 100000})), run_plan, "over the pixel budget")
    case("plan_negative_width.json", plan_json(strokes=[stroke(0, width_px=-1.0)]), run_plan, "has width -1")
    # What the fuzzers found (fuzz/, cargo-fuzz), kept as they were found.
    for found in sorted((HERE / "findings").glob("plan_*")):
        case(found.name, found.read_bytes(), run_plan, found.name)
    # G-code profiles
    export = ["export", "{plan}", "--gcode", "{out}/plan.gcode", "--profile", "{f}"]
    case("profile_garbage.toml", b"= = =\n", export, "profile_garbage.toml")
    case("profile_negative_feed.toml", GOOD_PROFILE.replace("draw_feed_mm_min = 3000", "draw_feed_mm_min = -1").encode(), export, "draw_feed_mm_min must be positive")
    case("profile_nan_feed.toml", GOOD_PROFILE.replace("travel_feed_mm_min = 6000", "travel_feed_mm_min = nan").encode(), export, "travel_feed_mm_min must be positive")
    case("profile_no_pen_up.toml", GOOD_PROFILE.replace('pen_up = ["M5"]', "pen_up = []").encode(), export, "pen_up and pen_down")
    case("profile_unknown_key.toml", (GOOD_PROFILE + "colour = 1\n").encode(), export, "colour")
    case("profile_not_utf8.toml", b"\xff\xfe\xfd", export, "UTF-8")
    # command-line arguments (no file)
    scene_args = ["plan", "--scene", "{scene}", "-o", "{out}"]
    case("args_zero_strokes", None, scene_args + ["-n", "0"], "n")
    case("args_more_strokes_than_pixels", None, scene_args + ["-n", "100000"], "more strokes than the image has pixels")
    case("args_zero_colours", None, scene_args + ["-k", "0"], "k")
    case("args_unknown_order", None, scene_args + ["--order", "spiral"], "spiral")
    case("args_max_pixels_zero", None, scene_args + ["--max-pixels", "0"], "max-pixels")
    case("args_scene_over_budget", None, scene_args + ["--max-pixels", "100"], "over the pixel budget of 100")
    case("args_negative_width", None, scene_args + ["-n", "20", "--width-px=-3"], "width_px")
    case("args_nothing_to_plan", None, ["plan", "-o", "{out}"], "give a photo")
    case("args_missing_scene", None, ["plan", "--scene", "{out}/none.npz", "-o", "{out}"], "none.npz")
    case("args_bad_timeout", None, ["plan", "{photo}", "--perception-timeout-s=-1", "-o", "{out}"], "perception-timeout-s")
    case("args_bad_trace_hz", None, ["run", "--scene", "{scene}", "-n", "20", "--trace-hz=-5", "-o", "{out}"], "trace-hz")
    case("args_unknown_flag", None, ["plan", "--scene", "{scene}", "--frobnicate", "-o", "{out}"], "frobnicate")
    case("args_export_nothing", None, ["export", "{plan}"], "nothing to export")
    for name, data in sorted(files.items()):
        (FILES / name).write_bytes(data)
    (HERE / "cases.json").write_text(json.dumps(cases, indent=1) + "\n")


if __name__ == "__main__":
    main()
