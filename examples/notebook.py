# %% [markdown]
# # layered-depth from Python: photo → plan → progress images
#
# A photo becomes a painting made of N opaque strokes in k colours **and** the order to draw
# them, so that whoever watches sees the silhouette of each object first and the detail
# later — the *layered depth* method of Ilinkin, Song and Kim. Everything here runs offline:
# the photo is scikit-image's astronaut and perception uses the built-in classic backends.
#
# This file is the percent-format twin of `notebook.ipynb` (`python examples/notebook.py`
# runs it as a script; `python examples/percent_to_ipynb.py` regenerates the notebook).
# Outputs go to `$LD_NOTEBOOK_OUT` (default `out/notebook`).

# %%
import os
from pathlib import Path

import ldcore
import numpy as np
from ldcore.perception import perceive
from PIL import Image
from skimage import data

OUT = Path(os.environ.get("LD_NOTEBOOK_OUT", "out/notebook"))
OUT.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## 1. Photo → scene
#
# Panoptic segmentation (things and stuff) and monocular depth (1 = nearest) by the perception
# sidecar (`ldcore.perception`, its own package). `"classic"` are the offline backends; with
# its `models` extra and local weights, `seg="auto"` and `depth="auto"` pick Mask2Former and
# Depth Anything / MiDaS instead. `perceive` returns a `PerceivedScene` (the arrays of a
# scene.npz); `ldcore.Scene.from_perception` checks it against the contract and hands it to
# the planner.

# %%
photo = data.astronaut()
perceived = perceive(photo, seg="classic", depth="classic")
scene = ldcore.Scene.from_perception(perceived)
scene.to_npz(OUT / "scene.npz")
print(scene)
names = scene.meta.get("segment_names", {})
for sid, thing, score in zip(
    scene.segment_id, scene.segment_isthing, scene.segment_score, strict=True
):
    kind = "thing" if thing else "stuff"
    print(f"  segment {sid:3d}  {kind}  score {score:.2f}  {names.get(str(sid), '')}")

# %%
# Photo, depth (bright = near) and segments, side by side.
depth_rgb = np.repeat((scene.depth * 255).astype(np.uint8)[..., None], 3, axis=-1)
rng = np.random.default_rng(0)
colours = rng.integers(40, 255, (int(scene.panoptic.max()) + 1, 3), dtype=np.uint8)
segments_rgb = colours[scene.panoptic]
overview = np.hstack([scene.image, depth_rgb, segments_rgb])[::2, ::2]
Image.fromarray(overview).save(OUT / "scene.png")
Image.fromarray(overview)

# %% [markdown]
# ## 2. Scene → plan
#
# `ldcore.plan` runs the planner (palette, seeds, depth frames, strokes, render) with the
# GIL released. The strokes come back as NumPy arrays: all points in one `(P, 2)` array with
# `offsets`, and one value per stroke for colour, segment, frame and depth bin.

# %%
plan = ldcore.plan(scene, n=2000, k=12, order="layered", seed=0)
mae = ldcore.mae(plan.painting, scene.image)
ssim = ldcore.ssim(plan.painting, scene.image)
print(plan)
print(f"MAE {mae:.1f}, SSIM {ssim:.3f}")
print("points", plan.points.shape, "offsets", plan.offsets.shape, "palette", plan.palette.shape)
print("first strokes: segment", plan.segment[:5], "frame", plan.frame[:5])
print("frames:", int(plan.frame.max()) + 1, "- predictions in painting order:")
for p in plan.meta["predictions"][:6]:
    print(f"  segment {p['segment']:3d}  {p['seeds']:4d} strokes  {p['frames']} frames")

# %% [markdown]
# ## 3. Progress images
#
# Snapshots after 50, 250, 500, 1000 and 2000 strokes: the astronaut's silhouette and face
# come first, the background later.

# %%
counts = list(plan.snapshots)
progress = np.hstack([plan.snapshots[c] for c in counts])[::2, ::2]
for c in counts:
    Image.fromarray(plan.snapshots[c]).save(OUT / f"progress_{c:04d}.png")
Image.fromarray(progress)

# %% [markdown]
# The same strokes in other orders, after 250 strokes. The layered order has drawn the
# astronaut's head and shoulders; scan-lines have drawn a band across the top, and the random
# order a scatter over everything. (MAE is not what the order is for: the random scatter
# covers more of the canvas early and so scores a lower MAE while showing no object.)

# %%
orders = ["layered", "interleaved", "scanline", "random"]
at_250 = {o: ldcore.plan(scene, n=2000, k=12, order=o, seed=0).render(upto=250) for o in orders}
for o, img in at_250.items():
    print(f"{o:12s} MAE after 250 strokes: {ldcore.mae(img, scene.image):6.1f}")
Image.fromarray(np.hstack(list(at_250.values()))[::2, ::2])

# %% [markdown]
# ## 4. Plan files
#
# `plan.mcap` is the canonical form (contract 2 in ARCHITECTURE.md: `/plan/meta` and one
# `/plan/stroke` per stroke, JSON with JSON Schema — open it in Foxglove); `plan.json` is the
# same as one document. Both read back into the same strokes.

# %%
plan.to_mcap(OUT / "plan.mcap")
plan.to_json(OUT / "plan.json")
back = ldcore.Plan.from_file(OUT / "plan.mcap")
assert len(back) == len(plan) == 2000
assert np.array_equal(back.points, plan.points)
assert np.array_equal(back.render(), plan.painting)
print("wrote", sorted(p.name for p in OUT.iterdir()))

# %% [markdown]
# ## 5. Two arms
#
# `ldcore.schedule(plan, cell)` assigns each stroke to the canvas half that holds most of it,
# runs both UR5e arms concurrently in plan order with pen changes at their own racks, and
# verifies the whole timeline (exact distances between the arms' collision shapes, fitted to
# Universal Robots' meshes, every 10 ms). The built-in cell is the paper's setup: a
# 160 x 200 mm sheet between two facing arms, each pen tilted 25 degrees with its top towards
# its own base so that the wrist housings stay behind the tip. The racks hold 8 pens, so this
# plan uses 4 colours, grouped by colour inside each depth frame to keep pen changes few.

# %%
plan4 = ldcore.plan(scene, n=300, k=4, group_colors=True)
sched = ldcore.schedule(plan4)
s = sched.summary
one_arm = s["single_arm_makespan_s"]
print(f"{s['arms']} arms: makespan {s['makespan_s'] / 60:.1f} min", end=" ")
print(f"(one arm alone: {one_arm / 60:.1f} min, ratio {s['makespan_ratio']:.2f})")
closest = s["min_separation"]["distance_mm"]
print(f"pen changes {s['pen_changes']}, closest approach {closest:.1f} mm")
use = {k: round(v) for k, v in s["time_s"]["left"].items()}
print("where the left arm's time goes (s):", use)
sched.to_mcap(OUT / "run.mcap")
print("strokes per arm:", np.bincount(sched.stroke_arm, minlength=2))
