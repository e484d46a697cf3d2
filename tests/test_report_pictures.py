"""The gallery's framing on photo-like scenes: one far-off instance is left out of the side
and top views (and named), the scale bar has a round length, no ground-truth legend without
ground truth."""

from __future__ import annotations

import numpy as np
import trimesh

from eval.framing import framed_instances
from eval.report.pictures import left_out, scale_bar, shared_views
from recon.scene import Camera, Instance, Scene


def _box(centre, size=0.5) -> tuple[np.ndarray, np.ndarray]:
    mesh = trimesh.creation.box(extents=(size, size, size))
    return (mesh.vertices + np.asarray(centre)).astype(np.float32), np.asarray(mesh.faces)


def _scene(centres: list[tuple[float, float, float]]) -> Scene:
    instances = []
    for k, c in enumerate(centres):
        v, f = _box(c)
        kind = "human" if k < 2 else "object"
        instances.append(Instance(f"i{k}", kind, "person" if kind == "human" else "bench", v, f))
    return Scene(Camera(f=100.0, cx=32.0, cy=32.0, width=64, height=64), instances,
                 image=np.zeros((64, 64, 3), np.uint8))


def test_a_far_object_is_left_out_and_named():
    scene = _scene([(0, 0, 4), (0.8, 0, 4.5), (-0.6, 0, 4.2), (0, 0, 40)])
    framed = framed_instances({"result": scene})
    assert framed == {"result": [0, 1, 2]}
    named = left_out({"result": scene}, framed)
    assert len(named) == 1 and "bench 3" in named[0] and "40.0 m" in named[0]


def test_a_compact_scene_keeps_every_instance():
    scene = _scene([(0, 0, 4), (0.8, 0, 4.5), (-0.6, 0, 4.2), (2.0, 0, 5.5)])
    assert framed_instances({"result": scene}) == {"result": [0, 1, 2, 3]}


def test_scale_bar_is_a_round_length_on_the_ground():
    points = np.array([[-1.5, 0.0, 3.0], [1.5, 1.7, 6.0]])  # 3 m wide
    verts, faces, length = scale_bar(points, floor_y=1.7)
    assert length == 0.5  # a fifth of 3 m is 0.6 m; the round length below it is 0.5 m
    assert np.isclose(np.ptp(verts[:, 0]), 0.5)
    assert np.isclose(verts[:, 1].max(), 1.7) and faces.shape == (12, 3)


def test_views_draw_only_the_framed_instances():
    scene = _scene([(0, 0, 4), (0.8, 0, 4.5), (-0.6, 0, 4.2), (0, 0, 40)])
    drawn = shared_views({"result": scene}, "ours", 48)
    side = drawn.pictures["result"]["side"]
    assert side.shape == (48, 48, 3) and drawn.left_out and drawn.scale_m > 0
    # the framed boxes fill a visible share of the side view (they would be dots if the
    # far box at 40 m were framed too)
    assert (np.abs(side.astype(int) - 235).sum(-1) > 30).mean() > 0.05


def test_a_photo_spread_over_tens_of_metres_frames_the_near_group():
    scene = _scene([(0, 0, 5), (1, 0, 6), (-1, 0, 5.5), (3, 0, 7), (0, 0, 30), (2, 0, 45)])
    assert framed_instances({"result": scene}) == {"result": [0, 1, 2, 3]}
