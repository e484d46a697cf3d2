"""Scene metrics (DESIGN.md §4): collision and depth-order errors over candidate pairs,
ground-truth metrics and the relative form, scored from any method's `recon-scene/1` output.

The metrics never import the method: they cast their own rays through the scene's camera.
"""

from eval.metrics.score import PairDetail, SceneScore, score_scene, score_scene_detailed
from eval.metrics.summary import (
    E_METRICS,
    METRIC_DESCRIPTIONS,
    METRIC_NAMES,
    average_over_images,
    format_table,
)

__all__ = [
    "E_METRICS",
    "METRIC_DESCRIPTIONS",
    "METRIC_NAMES",
    "PairDetail",
    "SceneScore",
    "average_over_images",
    "format_table",
    "score_scene",
    "score_scene_detailed",
]
