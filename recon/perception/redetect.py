"""Which detector re-detects an object on its inpainted crops (§3.3's "re-detect").

The paper runs its instance segmenter again on each inpainted image. Here:

- a detector that can run on a new image re-detects: the colour-key segmenter on the
  benchmark (``data.detector=colour_key``);
- a file-only detector (``data.detector=coco``: detections read from a results file, as on
  photographs) cannot run on an inpainted crop, so the box-prompted segmenter
  (``recon.perception.box_prompted``: GrabCut) re-segments the object, seeded by the original
  detection's box and mask. The caller logs and records that this stand-in was used.
"""

from __future__ import annotations

from dataclasses import dataclass

from recon.perception.detection import Detection, Detector

RUNNABLE = ("colour_key",)


@dataclass(frozen=True)
class Redetector:
    detector: Detector
    note: str | None  # set when the configured detector could not re-run


def redetector_for(detector_name: str, target: Detection, crop: tuple[int, int, int, int]
                   ) -> Redetector:
    """The detector that re-detects ``target`` on inpainted copies of the ``crop``
    (x0, y0, x1, y1 in full-image pixels) of its image."""
    if detector_name in RUNNABLE:
        from recon.perception import ColourKeySegmenter

        return Redetector(ColourKeySegmenter(), None)
    from recon.perception.box_prompted import BoxPromptedSegmenter

    segmenter = BoxPromptedSegmenter.from_detections([target]).for_crop(*crop)
    return Redetector(segmenter, f"detector '{detector_name}' reads a file and cannot re-run "
                                 "on inpainted crops: the box-prompted segmenter (GrabCut, "
                                 "seeded by the detection's box and mask) re-detects")
