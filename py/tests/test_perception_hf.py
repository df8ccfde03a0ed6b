"""transformers backends through their real code path, on tiny random models saved with
``save_pretrained`` into a temporary models folder (no download: HF_HUB_OFFLINE=1)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import HAVE_TORCH
from ldcore.perception import BackendUnavailableError, check_scene, perceive, registry
from ldcore.perception.coco import COCO_PANOPTIC_CATEGORIES, category_isthing
from ldcore.perception.hf import inverse_depth_to_contract, panoptic_from_queries
from scipy.stats import spearmanr
from support.models import M2F_LABELS

needs_torch = pytest.mark.skipif(not HAVE_TORCH, reason="torch/transformers not installed")


def test_inverse_depth_becomes_contract_depth_nearest_is_one():
    inv = np.tile(np.linspace(1.0, 50.0, 40, dtype=np.float32)[:, None], (1, 30))  # bottom = big
    d = inverse_depth_to_contract(inv, (60, 80))
    assert d.shape == (80, 60) and d.dtype == np.float32
    assert d.min() >= 0 and d.max() <= 1 and np.isfinite(d).all()
    assert d[-1].mean() > 0.99 and d[0].mean() < 0.01  # large inverse depth -> 1 (nearest)
    assert (np.diff(d[:, 10]) >= -1e-6).all()


def _onehot_logits(labels: list[int], num_labels: int = 133, conf: float = 12.0) -> np.ndarray:
    logits = np.zeros((len(labels), num_labels + 1), np.float32)
    for q, lab in enumerate(labels):
        logits[q, lab] = conf
    return logits


def test_panoptic_from_queries_fuses_stuff_dedupes_ids_and_maps_coco():
    id2label = {i: c[1] for i, c in enumerate(COCO_PANOPTIC_CATEGORIES)}
    h, w = 20, 40
    masks = np.full((6, h, w), -10.0, np.float32)
    masks[0, :8, :] = 10  # sky (label 119 -> COCO 187), part 1
    masks[1, 8:, :10] = 10  # person (0 -> 1)
    masks[2, :8, 30:] = 11  # sky again, should fuse with query 0
    masks[3, 8:, 10:20] = 10  # car (2 -> 3)
    masks[4, 8:, 20:30] = 10  # "no object" query: dropped
    masks[5, 8:, 30:] = -10  # never wins: pixels stay unlabeled
    labels = [119, 0, 119, 2, 133, 2]
    seg, segments = panoptic_from_queries(_onehot_logits(labels), masks, id2label)
    ids = [s.id for s in segments]
    assert ids == sorted(set(ids))  # unique, one entry per id
    by_cat = {s.category: s for s in segments}
    assert set(by_cat) == {187, 1, 3}
    assert not by_cat[187].isthing and by_cat[1].isthing and by_cat[3].isthing
    sky = by_cat[187].id
    assert (seg[:8, :] == sky).all()  # both sky queries fused into one segment
    assert (seg[8:, :10] == by_cat[1].id).all() and (seg[8:, 10:20] == by_cat[3].id).all()
    assert (seg[8:, 20:] == 0).all()  # unclaimed
    assert by_cat[1].name == "person" and by_cat[187].name == "sky-other-merged"


def test_panoptic_from_queries_never_reuses_an_id_after_a_fused_segment():
    # transformers' compute_segments would give the second car the person's id here.
    id2label = {i: c[1] for i, c in enumerate(COCO_PANOPTIC_CATEGORIES)}
    masks = np.full((4, 10, 40), -10.0, np.float32)
    for q in range(4):
        masks[q, :, q * 10 : (q + 1) * 10] = 10
    seg, segments = panoptic_from_queries(_onehot_logits([119, 0, 119, 2]), masks, id2label)
    ids = [s.id for s in segments]
    assert len(ids) == len(set(ids)) == 3
    assert len(np.unique(seg)) == 3
    assert {s.category for s in segments} == {187, 1, 3}


def _depth_raw(folder, rgb):
    """The model's own output on the processor's input (for the direction check)."""
    import torch
    from transformers import AutoImageProcessor, AutoModelForDepthEstimation

    proc = AutoImageProcessor.from_pretrained(folder, backend="pil")
    model = AutoModelForDepthEstimation.from_pretrained(folder).eval()
    with torch.no_grad():
        out = model(**proc(images=rgb, return_tensors="pt")).predicted_depth
    return out[0].numpy()


@needs_torch
@pytest.mark.parametrize(
    "backend, model_name",
    [
        ("midas", "dpt-hybrid-midas"),
        ("midas", "dpt-large"),
        ("depth-anything", "depth-anything-v2-small"),
    ],
)
def test_depth_backends_real_code_path(tiny_models, coffee, backend, model_name):
    scene = perceive(
        coffee,
        seg="classic",
        depth=backend,
        depth_model=model_name,
        models_dir=tiny_models,
        depth_sigma=0.0,  # compare unsmoothed output with the model's own
    )
    assert check_scene(scene)  # contract 1, checked by the native module
    arrays = scene.arrays()
    d = arrays["depth"]
    assert d.shape == coffee.shape[:2] and d.dtype == np.float32
    assert np.isfinite(d).all() and d.min() >= 0 and d.max() <= 1
    meta = scene.meta["depth"]
    assert meta["backend"] == backend and meta["model"] == model_name
    assert meta["model_id"] == registry.BY_NAME[model_name].source
    assert meta["weights_from"] == "models dir" and meta["sigma_px"] == 0.0
    assert "torch" in scene.meta["versions"] and "transformers" in scene.meta["versions"]
    # Direction: contract depth rises with the model's inverse depth (bigger = nearer).
    import cv2

    raw = _depth_raw(tiny_models / model_name, coffee)
    raw_full = cv2.resize(raw, (coffee.shape[1], coffee.shape[0]), interpolation=cv2.INTER_CUBIC)
    rho = spearmanr(raw_full.ravel()[::7], d.ravel()[::7]).statistic
    assert rho > 0.99


@needs_torch
def test_depth_smoothing_sigma_is_applied_and_recorded(tiny_models, coffee):
    sharp = perceive(coffee, seg="classic", depth="midas", models_dir=tiny_models, depth_sigma=0)
    soft = perceive(coffee, seg="classic", depth="midas", models_dir=tiny_models, depth_sigma=6)
    assert soft.meta["depth"]["sigma_px"] == 6.0
    import cv2

    blurred = cv2.GaussianBlur(sharp.depth, (0, 0), 6.0, borderType=cv2.BORDER_REPLICATE)
    expect = (blurred - blurred.min()) / (blurred.max() - blurred.min())
    np.testing.assert_allclose(soft.depth, expect, atol=1e-4)
    assert not np.allclose(soft.depth, sharp.depth, atol=1e-3)
    default = perceive(coffee, seg="classic", depth="classic")
    assert default.meta["depth"]["sigma_px"] == pytest.approx(0.005 * 600)


@needs_torch
def test_mask2former_real_code_path_random_outputs(tiny_models, coffee):
    scene = perceive(coffee, seg="mask2former", depth="classic", models_dir=tiny_models)
    assert check_scene(scene)
    arrays = scene.arrays()
    assert arrays["panoptic"].shape == coffee.shape[:2]
    allowed = {COCO_PANOPTIC_CATEGORIES[i][0] for i in M2F_LABELS}
    for sid, th, cat in zip(
        scene.segment_id, scene.segment_isthing, scene.segment_category, strict=True
    ):
        name = scene.meta["segment_names"][str(sid)]
        if cat == -1:
            assert name == "unlabeled" and th == 0
        else:
            assert cat in allowed
            assert bool(th) == category_isthing(int(cat))  # 0..79 things, 80..132 stuff
    assert scene.meta["segmentation"]["model_id"] == "facebook/mask2former-swin-tiny-coco-panoptic"


@needs_torch
def test_mask2former_real_code_path_hand_built_outputs(tiny_models, coffee, monkeypatch):
    """Run the real model and pre/post-processing, with its outputs replaced in a forward
    hook by hand-built ones: person / car / car / sky (two queries) / no-object / nothing."""
    import torch
    from ldcore.perception import hf

    loc = registry.locate("mask2former", None, tiny_models)
    _, model = hf._load_mask2former(loc.load_from, "cpu", True)

    def hook(_module, _inputs, output):
        q = output.class_queries_logits.shape[1]
        _, _, mh, mw = output.masks_queries_logits.shape
        cls = torch.full((1, q, 134), -20.0)
        cls[0, :, 133] = 20.0  # every query "no object" ...
        masks = torch.full((1, q, mh, mw), -20.0)
        plan = [(0, 0.95), (2, 0.9), (2, 0.85), (119, 0.99), (119, 0.97)]
        h2, w3 = mh // 2, mw // 3
        regions = [
            (slice(h2, mh), slice(0, w3)),
            (slice(h2, mh), slice(w3, 2 * w3)),
            (slice(h2, mh), slice(2 * w3, 5 * mw // 6)),
            (slice(0, h2), slice(0, mw // 2)),
            (slice(0, h2), slice(mw // 2, mw)),
        ]
        for k, ((label, p), region) in enumerate(zip(plan, regions, strict=True)):
            cls[0, k] = -20.0
            cls[0, k, label] = float(np.log(p / (1 - p)))
            cls[0, k, 133] = 0.0
            masks[0, k][region] = 20.0
        output.class_queries_logits = cls
        output.masks_queries_logits = masks
        return output

    handle = model.register_forward_hook(hook)
    try:
        scene = perceive(coffee, seg="mask2former", depth="classic", models_dir=tiny_models)
    finally:
        handle.remove()
    assert check_scene(scene)
    cats = scene.segment_category.tolist()
    assert sorted(cats) == sorted([1, 3, 3, 187, -1])  # sky fused once; unlabeled stuff added
    th = dict(zip(cats, scene.segment_isthing.tolist(), strict=False))
    assert th[1] == 1 and th[3] == 1 and th[187] == 0 and th[-1] == 0
    h, w = coffee.shape[:2]
    sky_id = scene.segment_id[cats.index(187)]
    assert (scene.panoptic[: h // 2 - 10] == sky_id).mean() > 0.99
    unl = scene.segment_id[cats.index(-1)]
    assert (scene.panoptic[h // 2 + 10 :, -w // 6 + 10 :] == unl).all()  # the right end
    person = scene.segment_score[cats.index(1)]
    assert abs(float(person) - 0.95) < 0.01
    assert scene.meta["categories"]["187"] == {"name": "sky-other-merged", "isthing": False}


@needs_torch
def test_auto_picks_local_models_and_says_so(tiny_models, coffee):
    scene = perceive(coffee, models_dir=tiny_models)
    assert scene.meta["segmentation"]["backend"] == "mask2former"
    assert scene.meta["depth"]["backend"] == "depth-anything"
    assert scene.meta["auto"][0].startswith("seg auto -> mask2former")


def test_auto_without_weights_is_offline_classic(tmp_path, coffee, monkeypatch):
    monkeypatch.setenv("LD_MODELS_DIR", str(tmp_path))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    scene = perceive(coffee)
    assert scene.meta["segmentation"]["backend"] == "classic"
    assert scene.meta["depth"]["backend"] == "classic"
    assert "no local weights" in scene.meta["auto"][0] or "not installed" in scene.meta["auto"][0]


def test_hf_cache_snapshot_is_found(tmp_path, monkeypatch):
    snap = tmp_path / "hub" / "models--Intel--dpt-hybrid-midas" / "snapshots" / "abc123"
    snap.mkdir(parents=True)
    (snap / "config.json").write_text("{}")
    (snap / "model.safetensors").write_bytes(b"x")
    (tmp_path / "hub" / "models--Intel--dpt-hybrid-midas" / "refs").mkdir()
    (tmp_path / "hub" / "models--Intel--dpt-hybrid-midas" / "refs" / "main").write_text("abc123")
    monkeypatch.setenv("HF_HOME", str(tmp_path))
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    monkeypatch.setenv("LD_MODELS_DIR", str(tmp_path / "none"))
    loc = registry.locate("midas", None)
    assert loc is not None and loc.where == "HF cache" and loc.path == snap


def test_missing_torch_names_the_extra(monkeypatch, coffee):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a, **k: None if name in ("torch", "transformers") else real(name, *a, **k),
    )
    for kw in ({"seg": "mask2former"}, {"depth": "midas"}, {"depth": "depth-anything"}):
        with pytest.raises(
            BackendUnavailableError, match=r"pip install './py/perception\[models\]'"
        ):
            perceive(coffee, **kw)


@needs_torch
def test_missing_weights_offline_names_models_fetch(tmp_path, coffee, monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    monkeypatch.delenv("HF_HUB_CACHE", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    for kw, name in (
        ({"depth": "midas"}, "dpt-hybrid-midas"),
        ({"depth": "depth-anything"}, "depth-anything-v2-small"),
        ({"seg": "mask2former"}, "mask2former-swin-tiny-coco-panoptic"),
    ):
        with pytest.raises(BackendUnavailableError, match=f"models fetch {name}"):
            perceive(coffee, models_dir=tmp_path / "empty", **kw)


def test_detectron2_missing_says_how_to_get_it(coffee):
    import importlib.util

    if importlib.util.find_spec("detectron2") is not None:
        pytest.skip("detectron2 is installed here")
    with pytest.raises(BackendUnavailableError, match="detectron2 is not installed"):
        perceive(coffee, seg="detectron2")


def test_detectron2_output_conversion():
    from ldcore.perception.d2 import from_detectron2_panoptic

    seg = np.zeros((4, 6), np.int32)
    seg[:2] = 1
    seg[2:, :3] = 2
    seg[2:, 3:] = 3
    info = [
        {"id": 2, "isthing": True, "category_id": 0, "score": 0.97, "instance_id": 0},
        {"id": 1, "isthing": False, "category_id": 40, "area": 12},  # stuff index 40 -> sky
        {"id": 3, "isthing": True, "category_id": 2, "score": 0.6, "instance_id": 1},
    ]
    stuff_classes = ["things"] + [
        c[1].replace("-other", "").replace("-merged", "") for c in COCO_PANOPTIC_CATEGORIES[80:]
    ]
    out, segments = from_detectron2_panoptic(
        seg,
        info,
        thing_classes=[c[1] for c in COCO_PANOPTIC_CATEGORIES[:80]],
        stuff_classes=stuff_classes,
    )
    by_id = {s.id: s for s in segments}
    assert stuff_classes[40] == "sky"
    assert by_id[1].category == 187 and not by_id[1].isthing and by_id[1].score == 1.0
    assert by_id[2].category == 1 and by_id[2].isthing and by_id[2].score == pytest.approx(0.97)
    assert by_id[3].category == 3
    assert (out == seg).all()
