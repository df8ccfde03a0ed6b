"""transformers models of the perception backends, built from configs without any weights.

One builder per architecture; the tests use tiny versions (saved with ``save_pretrained``
into a models folder laid out as the registry expects), the benchmark the released
architectures with random weights of the real size (the time of a forward pass does not depend
on the weights). Nothing is downloaded. torch and transformers are imported inside the
functions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

# Labels the tiny Mask2Former is biased towards: person, car (things); sky, grass (stuff).
M2F_LABELS = (0, 2, 119, 124)
STAGES_4 = ["stage1", "stage2", "stage3", "stage4"]
IMAGENET_MEAN = [0.485, 0.456, 0.406]
IMAGENET_STD = [0.229, 0.224, 0.225]


def _coco_id2label() -> dict[int, str]:
    from ldcore.perception.coco import COCO_PANOPTIC_CATEGORIES

    return {i: c[1] for i, c in enumerate(COCO_PANOPTIC_CATEGORIES)}


# --- architectures ------------------------------------------------------------------------


def dpt(**config: Any) -> Any:
    """DPT (ViT backbone) for depth estimation."""
    from transformers import DPTConfig, DPTForDepthEstimation

    return DPTForDepthEstimation(DPTConfig(**config)).eval()


def dpt_hybrid(bit: dict[str, Any], **config: Any) -> Any:
    """DPT-Hybrid (MiDaS v3): ViT on a BiT stem of three stages."""
    from transformers import BitConfig, DPTConfig, DPTForDepthEstimation

    stem = BitConfig(
        global_padding="same",
        layer_type="bottleneck",
        out_features=["stage1", "stage2", "stage3"],
        embedding_dynamic_padding=True,
        **bit,
    )
    return DPTForDepthEstimation(
        DPTConfig(
            is_hybrid=True,
            backbone_config=stem,
            reassemble_factors=[1, 1, 1, 0.5],
            readout_type="project",
            **config,
        )
    ).eval()


def depth_anything(backbone: dict[str, Any], **config: Any) -> Any:
    """Depth Anything: DPT head on a DINOv2 backbone (patch 14)."""
    from transformers import DepthAnythingConfig, DepthAnythingForDepthEstimation, Dinov2Config

    dino = Dinov2Config(patch_size=14, reshape_hidden_states=False, **backbone)
    return DepthAnythingForDepthEstimation(
        DepthAnythingConfig(backbone_config=dino, patch_size=14, **config)
    ).eval()


def mask2former(swin: dict[str, Any], **config: Any) -> Any:
    """Mask2Former with a Swin backbone and the 133 COCO-panoptic labels."""
    from transformers import Mask2FormerConfig, Mask2FormerForUniversalSegmentation, SwinConfig

    id2label = _coco_id2label()
    return Mask2FormerForUniversalSegmentation(
        Mask2FormerConfig(
            backbone_config=SwinConfig(out_features=STAGES_4, **swin),
            num_labels=133,
            id2label=id2label,
            label2id={v: k for k, v in id2label.items()},
            **config,
        )
    ).eval()


# --- processors -----------------------------------------------------------------------------


def midas_processor(side_px: int) -> Any:
    """MiDaS-style preprocessing: a fixed square input, mean/std 0.5."""
    from transformers import DPTImageProcessorPil

    return DPTImageProcessorPil(
        size={"height": side_px, "width": side_px},
        keep_aspect_ratio=False,
        ensure_multiple_of=1,
        image_mean=[0.5, 0.5, 0.5],
        image_std=[0.5, 0.5, 0.5],
        resample=3,
    )


def depth_anything_processor(side_px: int) -> Any:
    """Depth Anything's preprocessing: aspect kept, sides a multiple of 14, ImageNet stats."""
    from transformers import DPTImageProcessorPil

    return DPTImageProcessorPil(
        size={"height": side_px, "width": side_px},
        keep_aspect_ratio=True,
        ensure_multiple_of=14,
        resample=3,
        image_mean=IMAGENET_MEAN,
        image_std=IMAGENET_STD,
    )


def mask2former_processor(shortest_edge: int, longest_edge: int) -> Any:
    from transformers import Mask2FormerImageProcessorPil

    return Mask2FormerImageProcessorPil(
        size={"shortest_edge": shortest_edge, "longest_edge": longest_edge}, size_divisor=32
    )


# --- tiny models for the tests --------------------------------------------------------------

TINY_VIT = dict(hidden_size=32, num_hidden_layers=4, num_attention_heads=2, intermediate_size=37)
TINY_DPT = dict(
    TINY_VIT,
    image_size=64,
    patch_size=16,
    backbone_out_indices=[0, 1, 2, 3],
    fusion_hidden_size=16,
    head_in_index=-1,
)


def tiny_dpt(*, hybrid: bool) -> Any:
    if hybrid:
        return dpt_hybrid(
            dict(depths=[1, 1, 1], hidden_sizes=[16, 32, 64], embedding_size=16, num_groups=2),
            backbone_featmap_shape=[1, 64, 4, 4],
            neck_hidden_sizes=[16, 32, 32, 32],
            **TINY_DPT,
        )
    return dpt(neck_hidden_sizes=[16, 16, 16, 16], reassemble_factors=[4, 2, 1, 0.5], **TINY_DPT)


def tiny_depth_anything() -> Any:
    return depth_anything(
        dict(TINY_VIT, image_size=56, out_features=STAGES_4),
        reassemble_hidden_size=32,
        neck_hidden_sizes=[8, 16, 32, 32],
        fusion_hidden_size=16,
        head_hidden_size=8,
    )


def tiny_mask2former() -> Any:
    """A tiny Mask2Former whose every query is confidently one of :data:`M2F_LABELS`.

    Random weights give "no object" everywhere: the class head is hand-set instead (which
    label a query gets depends on its features)."""
    import torch

    model = mask2former(
        dict(
            embed_dim=16,
            depths=[1, 1, 1, 1],
            num_heads=[1, 1, 2, 2],
            window_size=4,
            image_size=64,
            patch_size=4,
        ),
        feature_size=32,
        mask_feature_size=32,
        hidden_dim=32,
        encoder_feedforward_dim=64,
        dim_feedforward=64,
        encoder_layers=1,
        decoder_layers=2,
        num_queries=12,
        num_attention_heads=2,
        common_stride=4,
    )
    with torch.no_grad():
        head = model.class_predictor
        head.weight.mul_(200.0)
        bias = torch.full_like(head.bias, -1e4)
        bias[list(M2F_LABELS)] = 0.0
        head.bias.copy_(bias)
    return model


def save_pretrained(folder: Path, model: Any, processor: Any) -> Path:
    """``model`` and ``processor`` saved into ``folder`` as transformers loads them."""
    folder.mkdir(parents=True, exist_ok=True)
    model.save_pretrained(folder)
    processor.save_pretrained(folder)
    return folder


def save_tiny_models(root: Path) -> Path:
    """The tiny models in a models folder laid out as the registry expects (seeded: the same
    weights every time)."""
    import torch

    for name, seed, build, processor in (
        ("dpt-hybrid-midas", 1, lambda: tiny_dpt(hybrid=True), midas_processor(64)),
        ("dpt-large", 1, lambda: tiny_dpt(hybrid=False), midas_processor(64)),
        ("depth-anything-v2-small", 2, tiny_depth_anything, depth_anything_processor(56)),
        (
            "mask2former-swin-tiny-coco-panoptic",
            3,
            tiny_mask2former,
            mask2former_processor(64, 128),
        ),
    ):
        torch.manual_seed(seed)
        save_pretrained(root / name, build(), processor)
    return root


# --- the released architectures, for the benchmark ------------------------------------------


def depth_anything_v2_small() -> Any:
    """Depth-Anything-V2-Small-hf's architecture (24.8M parameters)."""
    return depth_anything(
        dict(
            hidden_size=384,
            num_hidden_layers=12,
            num_attention_heads=6,
            intermediate_size=1536,
            image_size=518,
            out_features=["stage3", "stage6", "stage9", "stage12"],
            apply_layernorm=True,
        ),
        reassemble_hidden_size=384,
        reassemble_factors=[4, 2, 1, 0.5],
        neck_hidden_sizes=[48, 96, 192, 384],
        fusion_hidden_size=64,
        head_hidden_size=32,
        depth_estimation_type="relative",
    )


def dpt_hybrid_midas() -> Any:
    """Intel/dpt-hybrid-midas's architecture (ViT-B/16 on a BiT-R50 stem, ~123M parameters)."""
    return dpt_hybrid(
        dict(depths=[3, 4, 9]),
        backbone_featmap_shape=[1, 1024, 24, 24],
        neck_hidden_sizes=[256, 512, 768, 768],
        image_size=384,
    )


def mask2former_swin_tiny() -> Any:
    """facebook/mask2former-swin-tiny-coco-panoptic's architecture (47.4M parameters)."""
    return mask2former(
        dict(
            embed_dim=96,
            depths=[2, 2, 6, 2],
            num_heads=[3, 6, 12, 24],
            window_size=7,
            image_size=224,
            drop_path_rate=0.3,
        ),
        num_queries=100,
    )
