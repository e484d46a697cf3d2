"""Candidate pairs from the 2D boxes of the detections (DESIGN.md §3, §4).

Every method scored on the same image shares its detections, so pairs taken from the
boxes of the visible masks give every method the same denominators. An instance's box is
the tight box of its visible mask; without a mask, its ``bbox`` field; without either, the
box its mesh projects to (a fallback for scenes that carry no detections, which then no
longer share pairs across methods). Each box is grown about its centre by
``box_expansion`` times its width and height (default 0.1, i.e. 1.1x) and a pair is a
candidate when the grown boxes overlap with positive area.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from eval.metrics.raycast import projected_box
from recon.scene import Camera, Instance, Scene, mask_bbox

DEFAULT_BOX_EXPANSION = 0.1

Box = tuple[float, float, float, float]  # x0, y0, x1, y1 in pixels
Family = Literal["H", "HO"]


@dataclass(frozen=True)
class CandidatePair:
    """Two instance ids; for a human-object pair ``a`` is the human and ``b`` the object."""

    a: str
    b: str
    family: Family  # "H": human-human, "HO": human-object


def instance_box(inst: Instance, camera: Camera) -> Box | None:
    """The detection box of an instance (see the module docstring for the fallbacks)."""
    if inst.mask is not None:
        return mask_bbox(inst.mask)
    if inst.bbox is not None:
        return tuple(float(v) for v in inst.bbox)
    return projected_box(inst.vertices, camera)


def expand_box(box: Box, expansion: float) -> Box:
    """Grow ``box`` about its centre by ``expansion`` times its width and height."""
    x0, y0, x1, y1 = box
    dx, dy = 0.5 * expansion * (x1 - x0), 0.5 * expansion * (y1 - y0)
    return x0 - dx, y0 - dy, x1 + dx, y1 + dy


def boxes_overlap(p: Box, q: Box) -> bool:
    """True when the boxes share a region of positive area."""
    return min(p[2], q[2]) > max(p[0], q[0]) and min(p[3], q[3]) > max(p[1], q[1])


def candidate_pairs(scene: Scene, box_expansion: float = DEFAULT_BOX_EXPANSION
                    ) -> list[CandidatePair]:
    """Human-human pairs (in scene order) then human-object pairs whose grown boxes overlap."""
    boxes = {}
    for inst in scene.instances:
        box = instance_box(inst, scene.camera)
        if box is not None:
            boxes[inst.id] = expand_box(box, box_expansion)
    humans = [i.id for i in scene.humans() if i.id in boxes]
    objects = [i.id for i in scene.objects() if i.id in boxes]
    pairs = [CandidatePair(a, b, "H") for k, a in enumerate(humans) for b in humans[k + 1:]
             if boxes_overlap(boxes[a], boxes[b])]
    pairs += [CandidatePair(h, o, "HO") for h in humans for o in objects
              if boxes_overlap(boxes[h], boxes[o])]
    return pairs
