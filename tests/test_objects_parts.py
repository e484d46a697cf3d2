"""Labelled parts sit where they belong on each exemplar design (object frame: up is -y, the
shown side faces -z, a two-wheeler's front is +x), at the nominal size it is modelled at; the
library's exemplars are these designs resized to the typical adult size
(tests/test_object_sizes.py checks what must survive the resizing)."""

import numpy as np
import pytest

from recon.objects import ObjectLibrary, load_library


@pytest.fixture(scope="module")
def lib():
    return ObjectLibrary(load_library().built)


def _points(ex, part):
    return ex.vertices[ex.parts[part]]


def _height(ex, y):
    """Height above the ground plane of a point at object-frame ``y``."""
    return ex.ground_y - y


@pytest.mark.parametrize("category", ["bicycle", "motorcycle"])
def test_two_wheelers_stand_on_their_wheels_side_on(lib, category):
    for ex in lib.exemplars(category):
        front, rear = _points(ex, "front_wheel"), _points(ex, "rear_wheel")
        assert front[:, 1].max() == pytest.approx(ex.ground_y, abs=1e-4)
        assert rear[:, 1].max() == pytest.approx(ex.ground_y, abs=1e-4)
        front_axle, rear_axle = ex.part_anchors["front_wheel"], ex.part_anchors["rear_wheel"]
        assert front_axle[0] > 0.4 and rear_axle[0] < -0.4  # long axis x, front at +x
        assert ex.extents[0] == ex.extents.max()
        wheel_top = min(front[:, 1].min(), rear[:, 1].min())
        seat, bar = ex.part_anchors["seat"], ex.part_anchors["handlebar"]
        assert seat[1] < wheel_top and bar[1] < wheel_top  # above the wheels
        assert rear_axle[0] < seat[0] < front_axle[0]
        assert seat[0] < bar[0]  # the rider sits behind the bars
        assert 0.6 < _height(ex, seat[1]) < 1.0
        # The rider's right side faces the camera (-z).
        left, right = ex.part_anchors["left_grip"], ex.part_anchors["right_grip"]
        assert right[2] < -0.15 and left[2] > 0.15
        assert abs(left[0] - right[0]) < 1e-3 and abs(left[1] - right[1]) < 1e-3
        feet = [ex.part_anchors[p] for p in ex.parts if p.endswith(("pedal", "footpeg"))]
        assert len(feet) == 2 and all(_height(ex, f[1]) < 0.45 for f in feet)
        assert ex.contacts["seat"] == ("buttocks",)
        assert set(ex.contacts["handlebar"]) == {"left_hand", "right_hand"}


def test_wheel_diameters_are_real(lib):
    for category, lo, hi in (("bicycle", 0.60, 0.72), ("motorcycle", 0.55, 0.72)):
        for ex in lib.exemplars(category):
            for wheel in ("front_wheel", "rear_wheel"):
                span = np.ptp(_points(ex, wheel), axis=0)
                assert lo < span[0] < hi and lo < span[1] < hi, (ex.name, wheel, span)


def test_bench_seat_height_and_backrest(lib):
    for ex in lib.exemplars("bench"):
        seat = ex.part_anchors["seat"]
        assert _height(ex, seat[1]) == pytest.approx(0.45, abs=0.01)
        assert seat[1] == pytest.approx(_points(ex, "seat")[:, 1].min(), abs=1e-4)  # the top
        assert ex.extents[0] == ex.extents.max()  # long side faces the camera
    park = lib.get("bench/park")
    seat, back = park.part_anchors["seat"], park.part_anchors["backrest"]
    assert back[1] < seat[1] - 0.15  # above the seat
    assert back[2] > seat[2] + 0.1  # behind it, away from the camera
    assert _points(park, "backrest")[:, 2].min() > _points(park, "seat")[:, 2].max() - 0.1
    assert "backrest" not in lib.get("bench/backless").parts
    assert park.contacts == {"seat": ("buttocks",), "backrest": ("back",)}


def test_laptop_keyboard_low_and_screen_behind(lib):
    for ex in lib.exemplars("laptop"):
        keys, screen = ex.part_anchors["keyboard"], ex.part_anchors["screen"]
        assert _height(ex, keys[1]) == pytest.approx(0.019, abs=0.002)
        assert screen[1] < keys[1] - 0.05 and screen[2] > keys[2]
        assert _points(ex, "keyboard")[:, 1].max() < ex.ground_y - 0.015
        assert set(ex.contacts["keyboard"]) == {"left_hand", "right_hand"}
    small, wide = lib.get("laptop/13in"), lib.get("laptop/15in")
    # Opened wider, the lid reaches further back and less high.
    assert wide.extents[2] > small.extents[2] and wide.extents[1] < small.extents[1]


@pytest.mark.parametrize("category", ["skateboard", "surfboard"])
def test_deck_is_the_top_of_a_flat_board(lib, category):
    for ex in lib.exemplars(category):
        assert ex.extents[0] == ex.extents.max() and ex.extents[1] == ex.extents.min()
        deck = _points(ex, "deck")
        below = [p for p in ex.parts if p != "deck"]
        assert below
        for part in below:  # wheels, trucks, fins are all under the deck
            assert _points(ex, part)[:, 1].min() > deck[:, 1].min()
        anchor = ex.part_anchors["deck"]
        assert abs(anchor[0]) < 0.05 * ex.extents[0] and abs(anchor[2]) < 1e-3
        # The anchor is where a vertical line first meets the board from above.
        hits, _, _ = ex.to_trimesh().ray.intersects_location(
            [[anchor[0], -10.0, anchor[2]]], [[0.0, 1.0, 0.0]])
        assert hits[:, 1].min() == pytest.approx(anchor[1], abs=1e-4)
        assert set(ex.contacts["deck"]) == {"left_foot", "right_foot"}
    wheels = lib.get("skateboard/street").parts["wheels"]
    assert lib.get("skateboard/street").vertices[wheels, 1].max() == pytest.approx(
        lib.get("skateboard/street").ground_y, abs=1e-4)


@pytest.mark.parametrize("category", ["bat", "tennis_racket"])
def test_handle_is_the_thin_end_at_minus_x(lib, category):
    for ex in lib.exemplars(category):
        assert ex.extents[0] == ex.extents.max()
        handle = _points(ex, "handle")
        other = "barrel" if category == "bat" else "head"
        end = _points(ex, other)
        assert handle[:, 0].max() < 0 < end[:, 0].min()
        assert handle[:, 0].min() == pytest.approx(ex.vertices[:, 0].min(), abs=0.02)
        assert np.ptp(handle[:, 1]) < 0.5 * np.ptp(end[:, 1])  # thinner than the far end
        assert ex.part_anchors["handle"][0] < -0.2 * ex.extents[0]
        assert set(ex.contacts["handle"]) == {"left_palm", "right_palm"}


def test_racket_face_is_toward_the_camera(lib):
    for ex in lib.exemplars("tennis_racket"):
        assert ex.extents[2] == ex.extents.min()
        head = ex.part_anchors["head"]
        assert head[2] < 0  # on the string face seen from the camera
        assert head[2] == pytest.approx(
            _points(ex, "head")[np.abs(_points(ex, "head")[:, 1]) < 0.05, 2].min(), abs=0.011)
