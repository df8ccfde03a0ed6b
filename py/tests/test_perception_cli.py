"""``python -m ldcore.perception``: the JSON line, exit codes, bad input, no partial scene."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import HAVE_TORCH
from ldcore.perception import read_scene
from PIL import Image
from support.cli import run_cli_json


def cli(
    *args: str, env: dict | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess:
    e = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "ldcore.perception", *args],
        capture_output=True,
        text=True,
        env=e,
        cwd=cwd,
        timeout=300,
    )


def no_models_env(tmp_path: Path) -> dict:
    """An environment where no weights are found and nothing is downloaded."""
    return {
        "LD_MODELS_DIR": str(tmp_path / "no-models"),
        "XDG_CACHE_HOME": str(tmp_path / "xdg"),
        "HF_HOME": str(tmp_path / "hf"),
        "HF_HUB_OFFLINE": "1",
    }


def one_json_line(stdout: str) -> dict:
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    assert len(lines) == 1, stdout
    return json.loads(lines[0])


def only(tmp: Path) -> list[str]:
    return sorted(os.listdir(tmp))


@pytest.fixture
def photo(tmp_path, astronaut) -> Path:
    p = tmp_path / "astronaut.png"
    Image.fromarray(astronaut).save(p)
    return p


def test_classic_run_prints_one_json_summary_and_writes_the_scene(tmp_path, photo):
    out = tmp_path / "out" / "scene.npz"
    r = cli(str(photo), "-o", str(out), "--seg", "classic", "--depth", "classic", "--json")
    assert r.returncode == 0, r.stderr
    s = one_json_line(r.stdout)
    assert s["ok"] is True and s["scene"] == str(out)
    assert s["seg"]["backend"] == "classic" and s["depth"]["backend"] == "classic"
    assert 4 <= s["seg"]["segments"] <= 40 and s["seg"]["things"] >= 1
    assert s["size"] == [512, 512] and s["warnings"] == []
    assert {"load", "segmentation", "depth", "total", "write"} <= set(s["timings_s"])
    assert r.stderr == ""  # --json keeps stderr clean on success
    scene = read_scene(out)
    assert scene.meta["segmentation"]["backend"] == "classic"
    assert only(out.parent) == ["scene.npz"]


def test_auto_without_weights_says_what_it_picked(tmp_path, photo):
    out = tmp_path / "scene.npz"
    r = cli(str(photo), "-o", str(out), "--json", env=no_models_env(tmp_path))
    assert r.returncode == 0, r.stderr
    s = one_json_line(r.stdout)
    assert s["seg"]["backend"] == "classic" and s["depth"]["backend"] == "classic"
    assert s["auto"][0].startswith("seg auto -> classic (")
    assert "person: no local weights" in s["auto"][0]


def test_human_readable_mode(tmp_path, photo):
    r = cli(str(photo), "-o", str(tmp_path / "s.npz"), "--seg", "classic", "--depth", "classic")
    assert r.returncode == 0
    assert r.stdout.startswith("wrote ") and "segments" in r.stdout


def _write_png_header_only(path: Path, width: int, height: int) -> None:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))


def _bad_inputs(tmp_path: Path, astronaut: np.ndarray) -> dict[str, tuple[Path, str]]:
    cases: dict[str, tuple[Path, str]] = {}
    cases["missing"] = (tmp_path / "nope.jpg", "no such file")
    p = tmp_path / "empty.jpg"
    p.write_bytes(b"")
    cases["empty"] = (p, "empty file")
    p = tmp_path / "garbage.jpg"
    p.write_bytes(np.random.default_rng(0).integers(0, 255, 5000, dtype=np.uint8).tobytes())
    cases["corrupt"] = (p, "not an image")
    p = tmp_path / "truncated.png"
    full = tmp_path / "full.png"
    Image.fromarray(astronaut).save(full)
    p.write_bytes(full.read_bytes()[:3000])
    full.unlink()
    cases["truncated"] = (p, "cannot decode")
    p = tmp_path / "zero.png"
    _write_png_header_only(p, 0, 10)
    cases["zero-size"] = (p, "zero-size image (0x10)")
    p = tmp_path / "tiny.png"
    Image.fromarray(np.zeros((4, 4, 3), np.uint8)).save(p)
    cases["too small"] = (p, "too small")
    cases["folder"] = (tmp_path, "folder")
    return cases


@pytest.mark.parametrize(
    "case", ["missing", "empty", "corrupt", "truncated", "zero-size", "too small", "folder"]
)
def test_bad_input_exit_2_one_line_no_scene(tmp_path, astronaut, case):
    inputs = tmp_path / "in"
    inputs.mkdir()
    path, expect = _bad_inputs(inputs, astronaut)[case]
    outdir = tmp_path / "out"
    outdir.mkdir()
    r = cli(
        str(path),
        "-o",
        str(outdir / "scene.npz"),
        "--seg",
        "classic",
        "--depth",
        "classic",
        "--json",
    )
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ldcore.perception: error: ")
    assert expect in lines[0]
    err = one_json_line(r.stdout)
    assert err["ok"] is False and err["exit_code"] == 2 and err["kind"] == "bad_input"
    assert only(outdir) == []  # no scene.npz, no temp file


def test_bad_arguments_exit_2_one_line(tmp_path, photo):
    for args in (
        [str(photo)],  # no -o
        [str(photo), "-o", str(tmp_path / "s.npz"), "--seg", "magic"],
        [str(photo), "-o", str(tmp_path / "s.npz"), "--depth-sigma", "-1"],
    ):
        r = cli(*args)
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "s.npz").exists()


def test_a_failed_run_keeps_an_existing_scene(tmp_path, photo):
    out = tmp_path / "scene.npz"
    assert cli(str(photo), "-o", str(out), "--seg", "classic", "--depth", "classic").returncode == 0
    before = out.read_bytes()
    r = cli(str(tmp_path / "missing.png"), "-o", str(out))
    assert r.returncode == 2
    assert out.read_bytes() == before and only(tmp_path) == ["astronaut.png", "scene.npz"]


def _convert_case(tmp_path: Path, astronaut: np.ndarray, kind: str) -> Path:
    p = tmp_path / f"{kind}.png"
    if kind == "grey":
        Image.fromarray(astronaut).convert("L").save(p)
    elif kind == "rgba":
        rgba = np.dstack([astronaut, np.full(astronaut.shape[:2], 255, np.uint8)])
        rgba[:100, :100, 3] = 0
        Image.fromarray(rgba, "RGBA").save(p)
    elif kind == "grey16":
        g = Image.fromarray(astronaut).convert("L")
        Image.fromarray(np.asarray(g).astype(np.uint16) * 257).save(p)
    elif kind == "rgb16":
        import cv2

        cv2.imwrite(str(p), (astronaut[..., ::-1].astype(np.uint16) * 257))
    elif kind == "palette":
        Image.fromarray(astronaut).convert("P", palette=Image.Palette.ADAPTIVE).save(p)
    return p


@pytest.mark.parametrize(
    "kind, note",
    [
        ("grey", "converted greyscale to RGB"),
        ("rgba", "composited the alpha channel over white"),
        ("grey16", "converted 16-bit greyscale to 8-bit"),
        ("rgb16", "converted 16-bit RGB to 8-bit"),
        ("palette", "converted a palette image to RGB"),
    ],
)
def test_converted_inputs_work_and_say_so(tmp_path, astronaut, kind, note):
    p = _convert_case(tmp_path, astronaut, kind)
    out = tmp_path / "scene.npz"
    r = cli(str(p), "-o", str(out), "--seg", "classic", "--depth", "classic", "--json")
    assert r.returncode == 0, r.stderr
    s = one_json_line(r.stdout)
    assert any(note in w for w in s["warnings"]), s["warnings"]
    scene = read_scene(out)
    assert scene.image.shape == (512, 512, 3) and scene.image.dtype == np.uint8
    assert any(note in w for w in scene.meta["warnings"])
    if kind == "rgba":
        assert (scene.image[:100, :100] == 255).all()  # transparent -> white paper
    if kind == "grey16":
        expect = np.asarray(Image.fromarray(astronaut).convert("L"))
        assert np.abs(scene.image[..., 0].astype(int) - expect).max() <= 1


def test_huge_image_is_downscaled_and_says_so(tmp_path):
    big = np.zeros((2400, 3600, 3), np.uint8)
    big[..., 0] = np.linspace(0, 255, 3600, dtype=np.uint8)[None, :]
    big[600:1800, 1200:2400] = [30, 200, 40]
    p = tmp_path / "big.jpg"
    Image.fromarray(big).save(p, quality=90)
    out = tmp_path / "scene.npz"
    r = cli(str(p), "-o", str(out), "--seg", "classic", "--depth", "classic", "--json")
    assert r.returncode == 0, r.stderr
    s = one_json_line(r.stdout)
    assert s["size"] == [2048, 1365] and s["source_size"] == [3600, 2400]
    assert any("downscaled from 3600x2400 to 2048x1365" in w for w in s["warnings"])
    r = cli(
        str(p),
        "-o",
        str(out),
        "--seg",
        "classic",
        "--depth",
        "classic",
        "--json",
        "--max-side",
        "500",
    )
    assert one_json_line(r.stdout)["size"] == [500, 333]


def test_missing_person_weights_exit_1_names_the_fix(tmp_path, photo):
    outdir = tmp_path / "out"
    outdir.mkdir()
    r = cli(
        str(photo), "-o", str(outdir / "scene.npz"), "--seg", "person", env=no_models_env(tmp_path)
    )
    assert r.returncode == 1
    line = r.stderr.strip()
    assert "\n" not in line and "models fetch person" in line
    assert only(outdir) == []


@pytest.mark.skipif(not HAVE_TORCH, reason="without torch the error names the pip extra instead")
def test_missing_hf_weights_offline_exit_1_names_the_fix(tmp_path, photo):
    outdir = tmp_path / "out"
    outdir.mkdir()
    for args, name in (
        (["--depth", "depth-anything"], "depth-anything-v2-small"),
        (["--seg", "mask2former"], "mask2former-swin-tiny-coco-panoptic"),
    ):
        r = cli(
            str(photo),
            "-o",
            str(outdir / "scene.npz"),
            *args,
            "--json",
            env=no_models_env(tmp_path),
        )
        assert r.returncode == 1, r.stderr
        assert f"models fetch {name}" in r.stderr
        err = one_json_line(r.stdout)
        assert err["kind"] == "missing_backend" and err["exit_code"] == 1
    assert only(outdir) == []


def test_missing_torch_exit_1_names_the_extra(tmp_path, photo, monkeypatch, capsys):
    import importlib.util

    from ldcore.perception.cli import main

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a, **k: None if name in ("torch", "transformers") else real(name, *a, **k),
    )
    with pytest.raises(SystemExit) as exc:
        main([str(photo), "-o", str(tmp_path / "s.npz"), "--depth", "midas"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "pip install './py/perception[models]'" in err
    assert "models extra" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "s.npz").exists()


def test_models_list_json(tmp_path):
    r = cli("models", "list", "--json", env=no_models_env(tmp_path))
    assert r.returncode == 0, r.stderr
    info = one_json_line(r.stdout)
    names = {m["name"]: m for m in info["models"]}
    assert {
        "person",
        "mask2former-swin-tiny-coco-panoptic",
        "dpt-hybrid-midas",
        "depth-anything-v2-small",
    } <= set(names)
    assert names["depth-anything-v2-large"]["commercial_use"] is False
    assert "non-commercial" in names["depth-anything-v2-large"]["licence"]
    assert info["models_dirs"][0] == str(tmp_path / "no-models")
    r = cli("models", "fetch", "no-such-model")
    assert r.returncode == 2 and "unknown model" in r.stderr


def test_base_path_never_imports_torch(tmp_path, photo):
    code = (
        "import sys; from ldcore.perception import perceive, write_scene\n"
        f"perceive({str(photo)!r}, seg='auto', depth='auto')\n"
        "assert 'torch' not in sys.modules and 'transformers' not in sys.modules\n"
        "from ldcore.perception.cli import main\n"
        f"main([{str(photo)!r}, '-o', {str(tmp_path / 's.npz')!r}, '--json'])\n"
        "assert 'torch' not in sys.modules\n"
    )
    e = dict(os.environ, **no_models_env(tmp_path))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e)
    assert r.returncode == 0, r.stderr


def test_sidecar_scene_is_read_by_rust(tmp_path, photo):
    out = tmp_path / "scene.npz"
    r = cli(str(photo), "-o", str(out), "--seg", "classic", "--depth", "classic", "--json")
    assert r.returncode == 0, r.stderr
    s = one_json_line(r.stdout)
    info = run_cli_json("inspect", "--scene", str(out))
    assert (info["width_px"], info["height_px"]) == (512, 512)
    assert info["segments"] == s["seg"]["segments"] and info["things"] == s["seg"]["things"]
    assert info["meta"]["segmentation"]["backend"] == "classic"
