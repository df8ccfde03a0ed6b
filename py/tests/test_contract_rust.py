"""Contract tests across Python and Rust: NumPy and the perception sidecar write scene.npz,
the Rust reader (the real `ld-cli` binary) reads it or rejects it naming the key; the sidecar
writes exactly the keys the native module lists; SSIM and MAE reported by `ld-cli plan` agree
with scikit-image's."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from ldcore import _ldcore
from ldcore.perception import PerceivedScene, save_scene
from support.cli import run_cli, run_cli_json
from support.scenes import astronaut, contract_arrays


def inspect(path: Path):
    return run_cli("inspect", "--scene", str(path), "--json")


def test_the_sidecar_writes_exactly_the_keys_the_native_module_lists(tmp_path: Path) -> None:
    a = contract_arrays()
    scene = PerceivedScene(
        **{k: v for k, v in a.items() if k not in ("version", "meta_json")}, meta={"x": 1}
    )
    keys = tuple(key for key, _dtype, _shape in _ldcore.SCENE_KEYS)
    assert tuple(scene.arrays()) == keys, "in the contract's order"
    save_scene(tmp_path / "scene.npz", scene)
    with np.load(tmp_path / "scene.npz") as z:
        assert sorted(z.files) == sorted(keys)
    info = json.loads(inspect(tmp_path / "scene.npz").stdout)
    assert info["meta"] == {"x": 1} and info["segments"] == 2


def test_numpy_written_scene_is_read_by_rust(tmp_path: Path) -> None:
    p = tmp_path / "scene.npz"
    np.savez_compressed(p, **contract_arrays())
    r = inspect(p)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    assert (info["width_px"], info["height_px"], info["segments"], info["things"]) == (32, 24, 2, 1)
    assert info["painting_order"][0]["segment"] == 5  # the thing first
    assert info["meta"]["backend"] == "numpy-test"
    # uncompressed savez is read as well
    np.savez(tmp_path / "plain.npz", **contract_arrays())
    assert inspect(tmp_path / "plain.npz").returncode == 0


@pytest.mark.parametrize(
    ("key", "value", "expected"),
    [
        ("depth", lambda a: a["depth"].astype(np.float64), "'depth' must have dtype float32"),
        (
            "depth",
            lambda a: np.where(a["depth"] > 0.5, np.nan, a["depth"]).astype(np.float32),
            "finite",
        ),
        (
            "panoptic",
            lambda a: np.where(a["panoptic"] == 9, 77, a["panoptic"]).astype(np.int32),
            "id 77",
        ),
        ("image", lambda a: a["image"][..., :2].copy(), "'image' must have shape (H,W,3)"),
        (
            "segment_isthing",
            lambda a: a["segment_isthing"].astype(bool),
            "'segment_isthing' must have dtype uint8",
        ),
        ("version", lambda a: np.int32(3), "'version' must be 1"),
        ("meta_json", None, "missing key 'meta_json'"),
    ],
)
def test_broken_scenes_are_rejected_naming_the_key(
    tmp_path: Path, key: str, value, expected: str
) -> None:
    a = contract_arrays()
    if value is None:
        del a[key]
    else:
        a[key] = value(a)
    p = tmp_path / "scene.npz"
    np.savez_compressed(p, **a)
    r = inspect(p)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert expected in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_plan_metrics_match_scikit_image(tmp_path: Path) -> None:
    from PIL import Image
    from skimage.metrics import structural_similarity

    img = astronaut(4)  # 128x128
    a = contract_arrays(*img.shape[:2])
    a["image"] = img
    p = tmp_path / "scene.npz"
    np.savez_compressed(p, **a)
    out = tmp_path / "out"
    summary = run_cli_json(
        "plan", "--scene", str(p), "-n", "400", "-k", "8", "-o", str(out), "--no-gif"
    )
    painting = np.asarray(Image.open(out / "painting.png").convert("RGB"))
    mae = np.abs(painting.astype(np.int32) - img.astype(np.int32)).mean()
    ssim = structural_similarity(painting, img, channel_axis=-1)
    assert summary["mae"] == pytest.approx(mae, abs=1e-9)
    assert summary["ssim"] == pytest.approx(ssim, abs=1e-9)
    assert 0.0 < summary["ssim"] < 1.0
