"""The README's pens figure: what ``make demo PENS=FILE`` paints (painting.png and the dry-run's
sim_drawing.png) beside the calibration chart of the same pen file (``ld-cli pens chart FILE``),
each with its name above it, all scaled to one height.

Usage: ``.venv/bin/python py/scripts/pens_figure.py DEMO_DIR CHART_DIR [OUT.png]`` (default
``docs/pens-painting-chart.png``)
"""

from __future__ import annotations

import sys
from pathlib import Path

HEIGHT_PX = 320
GAP_PX = 10
CAPTION_PX = 22


def main(argv: list[str]) -> int:
    if len(argv) not in (2, 3):
        print("usage: pens_figure.py DEMO_DIR CHART_DIR [OUT.png]", file=sys.stderr)
        return 2
    from PIL import Image, ImageDraw

    demo, chart_dir = Path(argv[0]), Path(argv[1])
    out = Path(argv[2] if len(argv) > 2 else "docs/pens-painting-chart.png")
    try:
        painting = Image.open(demo / "painting.png").convert("RGB")
        sim = Image.open(demo / "sim_drawing.png").convert("RGB")
        chart = Image.open(chart_dir / "chart.png").convert("RGB")
    except OSError as e:
        hint = "run `make demo PENS=FILE` and `ld-cli pens chart FILE`"
        print(f"error: {e} ({hint})", file=sys.stderr)
        return 2

    def fit(im: Image.Image) -> Image.Image:
        return im.resize((round(im.width * HEIGHT_PX / im.height), HEIGHT_PX), Image.LANCZOS)

    h = HEIGHT_PX
    painting, sim, chart = fit(painting), fit(sim), fit(chart)
    panels = (
        (painting, "painting.png (the pens' colours)"),
        (sim, "sim_drawing.png (their tips)"),
        (chart, "chart.png (to calibrate them)"),
    )
    width = sum(im.width for im, _ in panels) + GAP_PX * (len(panels) - 1)
    sheet = Image.new("RGB", (width, CAPTION_PX + h), "white")
    draw = ImageDraw.Draw(sheet)
    x = 0
    for im, caption in panels:
        draw.text((x + 2, 4), caption, fill="black")
        sheet.paste(im, (x, CAPTION_PX))
        x += im.width + GAP_PX
    tmp = out.with_name(out.name + ".tmp")
    # a few pens' colours and their blends: an adaptive palette keeps them and the file small
    sheet.quantize(colors=128).save(tmp, format="PNG", optimize=True)
    tmp.replace(out)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
