"""COCO's 80 thing classes: names, the two id schemes detectors write, and the project's
categories among them.

- the 91-id scheme (1-90 with gaps at 12, 26, 29, 30, 45, 66, 68, 69, 71, 83): COCO's own
  annotation ids, written by Detectron2 with the built-in COCO metadata and by YOLO's
  ``val save_json=True``;
- the contiguous scheme (0-79): a model's class index (Detectron2's ``pred_classes``,
  PHOSA's ``CLASS_ID_MAP``, Ultralytics' ``model.names`` for COCO models).

Names follow Detectron2's and Ultralytics' COCO metadata ("tv", "couch", "cell phone", ...).
"""

from __future__ import annotations

from recon.categories import CATEGORIES, PERSON
from recon.errors import input_error

_IDS_91 = (1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24,
           25, 27, 28, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 46, 47, 48, 49,
           50, 51, 52, 53, 54, 55, 56, 57, 58, 59, 60, 61, 62, 63, 64, 65, 67, 70, 72, 73, 74,
           75, 76, 77, 78, 79, 80, 81, 82, 84, 85, 86, 87, 88, 89, 90)
COCO_NAMES: tuple[str, ...] = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat",
    "traffic light", "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat",
    "dog", "horse", "sheep", "cow", "elephant", "bear", "zebra", "giraffe", "backpack",
    "umbrella", "handbag", "tie", "suitcase", "frisbee", "skis", "snowboard", "sports ball",
    "kite", "baseball bat", "baseball glove", "skateboard", "surfboard", "tennis racket",
    "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair",
    "couch", "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse",
    "remote", "keyboard", "cell phone", "microwave", "oven", "toaster", "sink",
    "refrigerator", "book", "clock", "vase", "scissors", "teddy bear", "hair drier",
    "toothbrush")
COCO91_OF_NAME: dict[str, int] = dict(zip(COCO_NAMES, _IDS_91, strict=True))
NAME_OF_COCO91: dict[int, str] = {i: n for n, i in COCO91_OF_NAME.items()}
SCHEMES = ("90", "80")

# The project's category of a COCO name (PHOSA's eight objects and people).
_PROJECT_OF_NAME = {"baseball bat": "bat", "tennis racket": "tennis_racket"}
_ALIASES = {"bat": "baseball bat", "tennis_racket": "tennis racket", "racket": "tennis racket",
            "motorbike": "motorcycle", "bike": "bicycle", "sofa": "couch",
            "tvmonitor": "tv", "aeroplane": "airplane", "diningtable": "dining table",
            "pottedplant": "potted plant", "cellphone": "cell phone"}


def normalise_name(name: str) -> str:
    """A class name as COCO spells it ("Tennis_Racket" -> "tennis racket"); names COCO does
    not have come back lower-cased with spaces."""
    key = " ".join(str(name).strip().lower().replace("_", " ").replace("-", " ").split())
    return _ALIASES.get(key.replace(" ", "_"), _ALIASES.get(key, key))


def project_category(coco_name: str) -> str | None:
    """``"person"``, one of ``recon.categories.OBJECT_CATEGORIES``, or None for any other
    class (chairs, cups, ...: the method has no exemplars for them)."""
    name = _PROJECT_OF_NAME.get(coco_name, coco_name)
    return name if name == PERSON or name in CATEGORIES else None


def coco91_id(coco_name: str) -> int | None:
    return COCO91_OF_NAME.get(coco_name)


def name_of_id(category_id: int, scheme: str, source: object, field: str) -> str:
    """The COCO name of ``category_id`` under ``scheme`` ("90": ids 1-90, "80": 0-79)."""
    if scheme == "90":
        if category_id not in NAME_OF_COCO91:
            raise input_error(source, field, category_id,
                              "a COCO category id 1-90 (not one of the gaps 12, 26, 29, 30, "
                              "45, 66, 68, 69, 71, 83) as --coco-ids 90 says")
        return NAME_OF_COCO91[category_id]
    if not 0 <= category_id < len(COCO_NAMES):
        raise input_error(source, field, category_id, "a contiguous COCO class index 0-79 as "
                          "--coco-ids 80 says")
    return COCO_NAMES[category_id]
