"""COCO-panoptic categories (the 133 of panoptic_coco_categories.json).

``segment_category`` in scene.npz holds the *official* COCO-panoptic category id (1..200,
with gaps: person = 1, sky-other-merged = 187), not a model's contiguous label index. Models
trained on COCO panoptic (Mask2Former, Detectron2's Panoptic FPN) use the contiguous index
0..132 in this table's order: 0..79 are things, 80..132 stuff.
"""

from __future__ import annotations

# (category id, name, isthing), in the contiguous order used by COCO-panoptic models.
COCO_PANOPTIC_CATEGORIES: tuple[tuple[int, str, int], ...] = (
    (1, "person", 1),
    (2, "bicycle", 1),
    (3, "car", 1),
    (4, "motorcycle", 1),
    (5, "airplane", 1),
    (6, "bus", 1),
    (7, "train", 1),
    (8, "truck", 1),
    (9, "boat", 1),
    (10, "traffic light", 1),
    (11, "fire hydrant", 1),
    (13, "stop sign", 1),
    (14, "parking meter", 1),
    (15, "bench", 1),
    (16, "bird", 1),
    (17, "cat", 1),
    (18, "dog", 1),
    (19, "horse", 1),
    (20, "sheep", 1),
    (21, "cow", 1),
    (22, "elephant", 1),
    (23, "bear", 1),
    (24, "zebra", 1),
    (25, "giraffe", 1),
    (27, "backpack", 1),
    (28, "umbrella", 1),
    (31, "handbag", 1),
    (32, "tie", 1),
    (33, "suitcase", 1),
    (34, "frisbee", 1),
    (35, "skis", 1),
    (36, "snowboard", 1),
    (37, "sports ball", 1),
    (38, "kite", 1),
    (39, "baseball bat", 1),
    (40, "baseball glove", 1),
    (41, "skateboard", 1),
    (42, "surfboard", 1),
    (43, "tennis racket", 1),
    (44, "bottle", 1),
    (46, "wine glass", 1),
    (47, "cup", 1),
    (48, "fork", 1),
    (49, "knife", 1),
    (50, "spoon", 1),
    (51, "bowl", 1),
    (52, "banana", 1),
    (53, "apple", 1),
    (54, "sandwich", 1),
    (55, "orange", 1),
    (56, "broccoli", 1),
    (57, "carrot", 1),
    (58, "hot dog", 1),
    (59, "pizza", 1),
    (60, "donut", 1),
    (61, "cake", 1),
    (62, "chair", 1),
    (63, "couch", 1),
    (64, "potted plant", 1),
    (65, "bed", 1),
    (67, "dining table", 1),
    (70, "toilet", 1),
    (72, "tv", 1),
    (73, "laptop", 1),
    (74, "mouse", 1),
    (75, "remote", 1),
    (76, "keyboard", 1),
    (77, "cell phone", 1),
    (78, "microwave", 1),
    (79, "oven", 1),
    (80, "toaster", 1),
    (81, "sink", 1),
    (82, "refrigerator", 1),
    (84, "book", 1),
    (85, "clock", 1),
    (86, "vase", 1),
    (87, "scissors", 1),
    (88, "teddy bear", 1),
    (89, "hair drier", 1),
    (90, "toothbrush", 1),
    (92, "banner", 0),
    (93, "blanket", 0),
    (95, "bridge", 0),
    (100, "cardboard", 0),
    (107, "counter", 0),
    (109, "curtain", 0),
    (112, "door-stuff", 0),
    (118, "floor-wood", 0),
    (119, "flower", 0),
    (122, "fruit", 0),
    (125, "gravel", 0),
    (128, "house", 0),
    (130, "light", 0),
    (133, "mirror-stuff", 0),
    (138, "net", 0),
    (141, "pillow", 0),
    (144, "platform", 0),
    (145, "playingfield", 0),
    (147, "railroad", 0),
    (148, "river", 0),
    (149, "road", 0),
    (151, "roof", 0),
    (154, "sand", 0),
    (155, "sea", 0),
    (156, "shelf", 0),
    (159, "snow", 0),
    (161, "stairs", 0),
    (166, "tent", 0),
    (168, "towel", 0),
    (171, "wall-brick", 0),
    (175, "wall-stone", 0),
    (176, "wall-tile", 0),
    (177, "wall-wood", 0),
    (178, "water-other", 0),
    (180, "window-blind", 0),
    (181, "window-other", 0),
    (184, "tree-merged", 0),
    (185, "fence-merged", 0),
    (186, "ceiling-merged", 0),
    (187, "sky-other-merged", 0),
    (188, "cabinet-merged", 0),
    (189, "table-merged", 0),
    (190, "floor-other-merged", 0),
    (191, "pavement-merged", 0),
    (192, "mountain-merged", 0),
    (193, "grass-merged", 0),
    (194, "dirt-merged", 0),
    (195, "paper-merged", 0),
    (196, "food-other-merged", 0),
    (197, "building-other-merged", 0),
    (198, "rock-merged", 0),
    (199, "wall-other-merged", 0),
    (200, "rug-merged", 0),
)

PERSON_CATEGORY_ID = 1
NUM_THING_CLASSES = 80

_BY_ID: dict[int, tuple[int, str, int]] = {c[0]: c for c in COCO_PANOPTIC_CATEGORIES}
_BY_NAME: dict[str, tuple[int, str, int]] = {c[1]: c for c in COCO_PANOPTIC_CATEGORIES}


def _normalise_name(name: str) -> str:
    return name.strip().lower().replace("_", " ")


def category_from_contiguous(index: int) -> tuple[int, str, int] | None:
    """The category of a COCO-panoptic model's contiguous label index 0..132."""
    if 0 <= index < len(COCO_PANOPTIC_CATEGORIES):
        return COCO_PANOPTIC_CATEGORIES[index]
    return None


def category_from_name(name: str) -> tuple[int, str, int] | None:
    """Look a category up by its COCO-panoptic name (case and ``_``/space insensitive)."""
    found = _BY_NAME.get(name)
    if found is None:
        norm = _normalise_name(name)
        for cat in COCO_PANOPTIC_CATEGORIES:
            if _normalise_name(cat[1]) == norm:
                return cat
    return found


def category_name(category_id: int) -> str | None:
    cat = _BY_ID.get(category_id)
    return None if cat is None else cat[1]


def category_isthing(category_id: int) -> bool | None:
    cat = _BY_ID.get(category_id)
    return None if cat is None else bool(cat[2])
