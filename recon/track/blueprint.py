"""The viewer layout of a scene recording, built in one place.

The 3D camera-frame view (the live meshes, each stage's meshes under ``stages/<stage>``, the
initialisation ghost under ``init`` and the ground truth under ``ground_truth``), the input
image with its masks, one loss plot per stage, the scene's metrics and the annotations (the
occluder subsets, each candidate's fit score and the winner, depth-search choices), and an
"occluder subsets" tab: a 2D view per subset (inpainted image and refined mask) and a 3D view
of every candidate's fitted pose (``world/subsets``, the winner opaque).
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

WORLD = "world"
CAMERA = "world/camera"
LOSSES = "losses"
METRICS = "metrics"
ANNOTATIONS = "annotations"
SUBSETS = "world/subsets"  # each object's candidate fits, one per occluder subset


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
        rrb.Spatial3DView(origin=WORLD, contents=[f"+ {WORLD}/**", f"- {SUBSETS}/**"],
                          name="3D (camera frame)"),
        rrb.Vertical(rrb.Spatial2DView(origin=CAMERA, name="image + masks"), plots, notes,
                     row_shares=[2, 2, 1]),
        column_shares=[3, 2], name="scene")
    layout: rrb.Container = scene
    if image_folders:
        fits = rrb.Spatial3DView(origin=WORLD, contents=[f"+ {SUBSETS}/**",
                                                         f"+ {WORLD}/ground_truth/objects/**"],
                                 name="candidate fits")
        subsets = rrb.Grid(fits, *[rrb.Spatial2DView(origin=folder, name=folder)
                                   for folder in image_folders], name="occluder subsets")
        layout = rrb.Tabs(scene, subsets)
    return rrb.Blueprint(layout, rrb.TimePanel(timeline="step"), collapse_panels=True)
