"""Inpainting-based refinement on real benchmark scenes: removing the occluders gives a mask
closer to the object's full (amodal) silhouette than the occluded visible mask."""

from __future__ import annotations

import numpy as np
import torch

from recon.perception import ColourKeySegmenter, make_inpainter, refine_object_masks
from recon.render import render_meshes
from recon.scene_io import read_scene


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / max(1, (a | b).sum()))


def test_refined_masks_recover_hidden_objects(occluded_suite):
    detector = ColourKeySegmenter()
    gains = []
    for folder in occluded_suite:
        gt = read_scene(folder / "gt")
        image = gt.image
        detections = detector.detect(image)
        for inst in gt.objects():
            with torch.no_grad():
                amodal = render_meshes([torch.as_tensor(inst.vertices)],
                                       torch.as_tensor(inst.faces), gt.camera,
                                       with_depth=False).coverage[0].numpy()
            k = max(range(len(detections)), key=lambda j: _iou(detections[j].mask, inst.mask))
            assert detections[k].category == inst.category
            ref = refine_object_masks(image, detections, k, detector, make_inpainter("telea"),
                                      iou_threshold=0.05)
            assert ref.occluders, f"{folder.name}: no occluder found for {inst.id}"
            everything = ref.subsets[-1]  # all occluders removed
            assert everything.ok, everything.skip_reason
            plain = _iou(detections[k].mask, amodal)
            refined = _iou(everything.refined_mask, amodal)
            gains.append(refined - plain)
            print(f"{folder.name} {inst.id}: IoU with the full silhouette {plain:.3f} -> "
                  f"{refined:.3f}")
    print(f"average gain {np.mean(gains):+.3f} over {len(gains)} objects")
    assert len(gains) >= 3
    assert np.mean(gains) > 0.05
    assert sum(g > 0 for g in gains) >= len(gains) - 1
