"""Building blocks of the exemplars, on shapes whose answers are known."""

import numpy as np
import pytest

from recon.errors import ReconError
from recon.objects.assembly import Design, PartRule, Piece, assemble
from recon.objects.shapes import box, prism_xz, revolved_x, rod, rotated


def _design(*parts: PartRule) -> Design:
    # Modelling frame (y up, z toward the viewer): a 1.0 x 0.2 x 0.6 slab on the ground and
    # a 0.2 x 0.5 x 0.2 post standing on it, nearer the viewer.
    pieces = (Piece("base", box((1.0, 0.2, 0.6), (0.0, 0.1, 0.0))),
              Piece("post", box((0.2, 0.5, 0.2), (0.3, 0.45, 0.1))))
    return Design("bench", "test", "slab and post", pieces, parts)


def test_union_is_closed_and_moved_to_the_object_frame():
    ex = assemble(_design(PartRule("post", ("post",), "top", contacts=("left_hand",))))
    mesh = ex.to_trimesh()
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(1.0 * 0.2 * 0.6 + 0.2 * 0.5 * 0.2, rel=1e-5)
    np.testing.assert_allclose(ex.vertices.min(axis=0), [-0.5, -0.35, -0.3], atol=1e-6)
    np.testing.assert_allclose(ex.vertices.max(axis=0), [0.5, 0.35, 0.3], atol=1e-6)
    assert ex.ground_y == pytest.approx(0.35)
    # Up is -y and the viewer side is -z: the post's top centre is at y = -0.35, z = -0.1.
    np.testing.assert_allclose(ex.part_anchors["post"], [0.3, -0.35, -0.1], atol=1e-6)
    post = ex.vertices[ex.parts["post"]]
    assert np.all(post[:, 1] <= 0.15 + 1e-6) and np.all(np.abs(post[:, 0] - 0.3) <= 0.1 + 1e-6)
    # Every corner of the post's top is labelled.
    assert np.sum(np.isclose(post[:, 1], -0.35)) == 4
    assert ex.contacts == {"post": ("left_hand",)}


def test_facing_region_and_front_anchor_select_by_geometry():
    ex = assemble(_design(
        PartRule("base_top", ("base",), facing=(0.0, 1.0, 0.0)),
        PartRule("base_left", ("base",), region=((-1.0, -1.0, -1.0), (0.0, 1.0, 1.0))),
        PartRule("base_front", ("base",), "front"),
    ))
    top = ex.vertices[ex.parts["base_top"]]
    np.testing.assert_allclose(top[:, 1], 0.15, atol=1e-6)  # model y = 0.2
    assert len(top) >= 8  # slab corners and where the post meets the slab
    left = ex.vertices[ex.parts["base_left"]]
    assert len(left) == 4 and np.all(left[:, 0] == -0.5)
    np.testing.assert_allclose(ex.part_anchors["base_front"], [0.0, 0.25, -0.3], atol=1e-6)


@pytest.mark.parametrize("rule, message", [
    (PartRule("nothing", ("base",), region=((5.0, 5.0, 5.0), (6.0, 6.0, 6.0))),
     "part 'nothing' selects no vertex"),
    (PartRule("post", ("post",), contacts=("left_elbow",)), r"contacts \['left_elbow'\]"),
    (PartRule("post", ("post",), anchor="middle"), "anchor 'middle'"),
    (PartRule("post", ("pillar",)), r"pieces \['pillar'\]"),
])
def test_bad_rules_raise(rule, message):
    with pytest.raises(ReconError, match=message):
        assemble(_design(rule))


def test_primitives_have_the_asked_geometry():
    r = rod((0.0, 0.0, 0.0), (0.0, 0.3, 0.4), 0.02, 8).bounding_box()
    assert r[4] == pytest.approx(0.3 + 0.02 * 0.8, abs=1e-6)  # cap tilted by the rod's slope
    assert r[5] == pytest.approx(0.4 + 0.02 * 0.6, abs=1e-6)
    plan = prism_xz([(0.0, 0.0), (1.0, 0.0), (0.0, 0.5)], 0.1, 0.3)  # a right triangle
    assert plan.bounding_box() == pytest.approx((0.0, 0.1, 0.0, 1.0, 0.3, 0.5))
    assert plan.volume() == pytest.approx(0.5 * 1.0 * 0.5 * 0.2)
    cone = revolved_x([(0.0, 0.0), (1.0, 0.0), (1.0, 0.5)], 64)
    assert cone.bounding_box()[0:4:3] == pytest.approx((0.0, 1.0))
    assert cone.volume() == pytest.approx(np.pi * 0.25 / 3, rel=0.01)
    turned = rotated(box((1.0, 0.1, 0.1), (0.5, 0.0, 0.0)), (0.0, 0.0, 1.0), 90.0, (0, 0, 0))
    assert turned.bounding_box() == pytest.approx((-0.05, 0.0, -0.05, 0.05, 1.0, 0.05))
