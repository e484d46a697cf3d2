"""The viewer layout of a scene recording, built in one place.

The 3D camera-frame view (the live meshes, each stage's meshes under ``stages/<stage>``, the
initialisation ghost under ``init`` and the ground truth under ``ground_truth``), the input
image with its masks, one loss plot per stage, the scene's metrics and the annotations (the
occluder subsets and depth-search choices), and a 2D view per occluder subset (inpainted image
and refined mask).
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

WORLD = "world"
CAMERA = "world/camera"
LOSSES = "losses"
METRICS = "metrics"
ANNOTATIONS = "annotations"


def build_blueprint(stages: Sequence[str] = (), image_folders: Sequence[str] = ()) -> rrb.Blueprint:
    """Layout for a scene; ``stages`` get a loss plot each, ``image_folders`` a 2D view each."""
    if stages:
        plots: rrb.Container | rrb.View = rrb.Tabs(
            *[rrb.TimeSeriesView(origin=f"{LOSSES}/{stage}", name=f"losses: {stage}")
              for stage in stages])
    else:
        plots = rrb.TimeSeriesView(origin=LOSSES, name="losses")
    notes = rrb.Horizontal(rrb.TextDocumentView(origin=METRICS, name="metrics"),
                           rrb.TextLogView(origin=ANNOTATIONS, name="choices"))
    scene = rrb.Horizontal(
        rrb.Spatial3DView(origin=WORLD, name="3D (camera frame)"),
        rrb.Vertical(rrb.Spatial2DView(origin=CAMERA, name="image + masks"), plots, notes,
                     row_shares=[2, 2, 1]),
        column_shares=[3, 2], name="scene")
    layout: rrb.Container = scene
    if image_folders:
        subsets = rrb.Grid(*[rrb.Spatial2DView(origin=folder, name=folder)
                             for folder in image_folders], name="occluder subsets")
        layout = rrb.Tabs(scene, subsets)
    return rrb.Blueprint(layout, rrb.TimePanel(timeline="step"), collapse_panels=True)
