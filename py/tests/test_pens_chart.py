"""`ld-cli pens chart` and `ld-cli pens measure` with the real sidecar: the chart's markers are
OpenCV's DICT_4X4_50 ids 0-3 and OpenCV finds them in chart.png; synthetic photos of the
chart (turned 30°, light uneven by ±15 %, a warm tint, JPEG quality 80) give every pen's
colour back within CIEDE2000 4 of the pen file's; a photo with a marker covered or a patch
covered is refused with exit 2 and one line naming what was not found."""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_cli

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "pens" / "example.toml"


def example_pens() -> list[tuple[str, str]]:
    """(name, colour) of each pen of pens/example.toml, in file order."""
    return re.findall(r'name = "(.*)"\ncolor = "(#[0-9a-f]{6})"', EXAMPLE.read_text())


def run(*args: str) -> tuple[int, str, str]:
    r = run_cli(*args, env=dict(os.environ, LD_PYTHON=sys.executable))
    return r.returncode, r.stdout, r.stderr


@pytest.fixture(scope="module")
def chart(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    out = tmp_path_factory.mktemp("chart")
    code, stdout, stderr = run("pens", "chart", str(EXAMPLE), "-o", str(out), "--json")
    assert code == 0, stderr
    return out, json.loads(stdout)


def _rgb(path: Path) -> np.ndarray:
    import cv2

    return cv2.cvtColor(cv2.imread(str(path), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)


def _lin(srgb8: np.ndarray) -> np.ndarray:
    c = srgb8.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _srgb8(lin: np.ndarray) -> np.ndarray:
    c = np.clip(lin, 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.clip(np.round(s * 255), 0, 255).astype(np.uint8)


def photo_of(
    chart_rgb: np.ndarray,
    *,
    yaw_deg: float = 0.0,
    pitch_deg: float = 0.0,
    light: float = 0.0,
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0),
    jpeg: int | None = None,
    frame_px: int = 1400,
) -> bytes:
    """A camera's view of the chart: the sheet turned `yaw_deg` about its vertical axis and
    `pitch_deg` about its horizontal one (pinhole camera), on a dark table; the light varying
    by ±`light` across the photo; a tint (linear-light gains); PNG or JPEG bytes."""
    import cv2

    h, w = chart_rgb.shape[:2]
    # The sheet in 3D (px of the chart, centred), turned, 2.2 sheet heights from the camera.
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], np.float64)
    xyz = np.column_stack([corners - [w / 2, h / 2], np.zeros(4)])
    ry, rx = np.radians(yaw_deg), np.radians(pitch_deg)
    rot_y = np.array([[np.cos(ry), 0, np.sin(ry)], [0, 1, 0], [-np.sin(ry), 0, np.cos(ry)]])
    rot_x = np.array([[1, 0, 0], [0, np.cos(rx), -np.sin(rx)], [0, np.sin(rx), np.cos(rx)]])
    cam = xyz @ (rot_x @ rot_y).T + [0, 0, 2.2 * h]
    f = frame_px * 0.75 * 2.2
    proj = cam[:, :2] / cam[:, 2:] * f + frame_px / 2
    m = cv2.getPerspectiveTransform(corners.astype(np.float32), proj.astype(np.float32))
    blurred = cv2.GaussianBlur(chart_rgb, (0, 0), 1.2)
    img = cv2.warpPerspective(
        blurred, m, (frame_px, frame_px), flags=cv2.INTER_AREA, borderValue=(45, 42, 40)
    )
    lin = _lin(img)
    yy, xx = np.mgrid[0:frame_px, 0:frame_px] / (frame_px - 1) * 2 - 1
    gain = 1 + light * np.clip(0.8 * xx + 0.6 * yy * yy - 0.3, -1, 1)
    lin = lin * gain[..., None] * np.array(tint) * 0.78
    out = cv2.cvtColor(_srgb8(lin), cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(
        ".jpg" if jpeg else ".png",
        out,
        [cv2.IMWRITE_JPEG_QUALITY, jpeg] if jpeg else [],
    )
    assert ok
    return buf.tobytes()


WARM = (1.10, 1.0, 0.82)
DISTORTIONS: dict[str, dict[str, object]] = {
    "none": {},
    "perspective 30°": {"yaw_deg": 30.0, "pitch_deg": 8.0},
    "light ±15 %": {"light": 0.15},
    "warm tint": {"tint": WARM},
    "JPEG 80": {"jpeg": 80},
    "all at once": {"yaw_deg": 30.0, "pitch_deg": 8.0, "light": 0.15, "tint": WARM, "jpeg": 80},
}


def measure(tmp: Path, photo: bytes, name: str = "photo.jpg") -> tuple[int, str, str, Path]:
    p = tmp / name
    p.write_bytes(photo)
    out = tmp / f"{name}.measured.toml"
    code, stdout, stderr = run(
        "pens", "measure", str(p), "--pens", str(EXAMPLE), "-o", str(out), "--json"
    )
    return code, stdout, stderr, out


def hex_rgb(s: str) -> list[int]:
    return [int(s[i : i + 2], 16) for i in (1, 3, 5)]


def delta_e00(a: list[int], b: list[int]) -> float:
    """scikit-image's CIEDE2000 (an implementation apart from ld-core's) of two sRGB colours."""
    from skimage.color import deltaE_ciede2000, rgb2lab

    lab = rgb2lab(np.array([[a, b]], np.float64) / 255.0)
    return float(deltaE_ciede2000(lab[0, 0], lab[0, 1]))


def test_the_chart_markers_are_opencvs_and_opencv_finds_them(chart: tuple[Path, dict]) -> None:
    import cv2

    out, summary = chart
    assert summary["markers"] == {"dictionary": "DICT_4X4_50", "ids": [0, 1, 2, 3], "side_mm": 24.0}
    png = _rgb(out / "chart.png")
    assert png.shape[:2] == (2000, 1600)  # 160 x 200 mm at 10 px per mm
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    corners, ids, _ = cv2.aruco.ArucoDetector(d).detectMarkers(
        cv2.cvtColor(png, cv2.COLOR_RGB2GRAY)
    )
    assert sorted(ids.ravel().tolist()) == [0, 1, 2, 3]
    centre = {int(i): c.reshape(4, 2).mean(0) for i, c in zip(ids.ravel(), corners, strict=True)}
    w, h = 1600, 2000
    assert centre[0][0] < w / 2 and centre[0][1] < h / 2  # top-left
    assert centre[1][0] > w / 2 and centre[1][1] < h / 2  # top-right
    assert centre[2][0] > w / 2 and centre[2][1] > h / 2  # bottom-right
    assert centre[3][0] < w / 2 and centre[3][1] > h / 2  # bottom-left
    # The SVG: one layer per pen, labelled and stroked as vpype reads layers.
    svg = (out / "chart.svg").read_text()
    pens = example_pens()
    assert len(pens) == 12
    for i, (name, color) in enumerate(pens):
        assert f'inkscape:label="{i + 2} {name}" stroke="{color}"' in svg
        assert f">{name}</text>" in svg


@pytest.mark.parametrize("name", list(DISTORTIONS))
def test_every_pen_comes_back_within_delta_e00_4(
    chart: tuple[Path, dict], tmp_path: Path, name: str
) -> None:
    out, _ = chart
    png = _rgb(out / "chart.png")
    code, stdout, stderr, measured = measure(tmp_path, photo_of(png, **DISTORTIONS[name]))  # type: ignore[arg-type]
    assert code == 0, stderr
    summary = json.loads(stdout)
    truth = dict(example_pens())
    text = measured.read_text()
    assert [r["name"] for r in summary["pens"]] == list(truth)
    des = []
    for row in summary["pens"]:
        assert row["nominal"] == truth[row["name"]]
        assert f'name = "{row["name"]}"\ncolor = "{row["measured"]}"' in text
        de = delta_e00(hex_rgb(row["nominal"]), hex_rgb(row["measured"]))
        # ld-core's CIEDE2000 in the summary agrees with scikit-image's.
        assert abs(row["delta_e00"] - de) < 0.02, (row, de)
        des.append(de)
    print(f"{name}: ΔE00 max {max(des):.2f} median {float(np.median(des)):.2f}")
    assert max(des) <= 4.0, dict(zip(truth, np.round(des, 2), strict=True))
    assert 'paper = "#ffffff"' in text


def _box(mask: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(mask)
    return int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1


def test_a_covered_marker_is_named(chart: tuple[Path, dict], tmp_path: Path) -> None:
    out, _ = chart
    png = _rgb(out / "chart.png").copy()
    h, w = png.shape[:2]
    black = png.sum(axis=2) == 0
    black[: h // 2] = False
    black[:, : w // 2] = False
    x0, y0, x1, y1 = _box(black)  # marker 2, bottom-right
    png[y0 + (y1 - y0) // 3 : y1 + 30, x0 - 30 : x1 + 30] = (214, 168, 140)  # a thumb
    code, stdout, stderr, measured = measure(tmp_path, photo_of(png, yaw_deg=20, jpeg=85))
    assert code == 2, stderr
    assert stderr.strip().count("\n") == 0, stderr
    assert "marker 2 (bottom-right)" in stderr and "not found" in stderr, stderr
    assert "marker 0" not in stderr and "marker 3" not in stderr, stderr
    assert not measured.exists()


def test_a_covered_patch_is_named(chart: tuple[Path, dict], tmp_path: Path) -> None:
    out, _ = chart
    png = _rgb(out / "chart.png").copy()
    x0, y0, x1, y1 = _box(np.all(png == (0xEF, 0x7D, 0x22), axis=2))  # "orange", pen 5
    png[y0 - 40 : y1 + 40, x0 - 60 : x0 + (x1 - x0) * 3 // 5] = (214, 168, 140)
    code, stdout, stderr, measured = measure(tmp_path, photo_of(png, yaw_deg=20, jpeg=85))
    assert code == 2, stderr
    assert stderr.strip().count("\n") == 0, stderr
    assert 'pen[5] "orange"' in stderr and "covered" in stderr, stderr
    assert not measured.exists()


def test_a_photo_without_the_chart_is_refused(tmp_path: Path) -> None:
    import cv2

    ok, buf = cv2.imencode(".png", np.full((300, 400, 3), 128, np.uint8))
    code, _, stderr, measured = measure(tmp_path, buf.tobytes(), "grey.png")
    assert code == 2, stderr
    assert "no DICT_4X4_50 marker of the chart found" in stderr, stderr
    assert not measured.exists()
