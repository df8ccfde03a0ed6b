"""The README's demo figure: painting.png, overdraw.png and sim_drawing.png of a `make demo`
folder side by side, each with its name above it.

Usage: ``.venv/bin/python py/scripts/demo_figure.py [DEMO_DIR] [OUT.png]`` (default
``out/demo`` and ``docs/demo-painting-overdraw-sim.png``)
"""

from __future__ import annotations

import sys
from pathlib import Path

PANELS = (
    ("painting.png", "painting.png (plan)"),
    ("overdraw.png", "overdraw.png"),
    ("sim_drawing.png", "sim_drawing.png (rapier dry-run)"),
)
GAP_PX = 10
CAPTION_PX = 22


def main(argv: list[str]) -> int:
    if len(argv) > 2:
        print("usage: demo_figure.py [DEMO_DIR] [OUT.png]", file=sys.stderr)
        return 2
    from PIL import Image, ImageDraw

    demo = Path(argv[0] if argv else "out/demo")
    out = Path(argv[1] if len(argv) > 1 else "docs/demo-painting-overdraw-sim.png")
    try:
        images = [Image.open(demo / name).convert("RGB") for name, _ in PANELS]
    except OSError as e:
        print(f"error: {e} (run `make demo` first)", file=sys.stderr)
        return 2
    width = sum(im.width for im in images) + GAP_PX * (len(images) - 1)
    height = CAPTION_PX + max(im.height for im in images)
    sheet = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(sheet)
    x = 0
    for im, (_, caption) in zip(images, PANELS, strict=True):
        draw.text((x + 2, 4), caption, fill="black")
        sheet.paste(im, (x, CAPTION_PX))
        x += im.width + GAP_PX
    tmp = out.with_name(out.name + ".tmp")
    sheet.save(tmp, format="PNG", optimize=True)
    tmp.replace(out)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
