"""BlazePose as the person initialiser: the real model on two real COCO photos (a tennis
player standing, a man beside a motorcycle; tests/data/README.md says where they come from)
puts its landmarks on the person, the anny fitted to them overlaps COCO's own mask better
than the silhouette fit does and stands 1.45-2.0 m tall; placed again against the mask it
overlaps it better still, and a placement that would not is dropped; a box of background
falls back to the silhouette fit; a person the 1.1 x square misses is found in the 1.25 x
one; implausible landmarks, a neighbour's among them, are named."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from recon.errors import ReconError
from recon.inputs.blazepose_init import (
    BODY_LANDMARKS,
    BlazePoseSettings,
    implausible,
    person_region,
    share_inside,
    solve_translation,
)
from recon.scene import Camera

DATA = Path(__file__).parent / "data"
PHOTOS = ("000000000415", "000000000086")  # the tennis player, the motorcyclist
BACKGROUND = (190.0, 420.0, 350.0, 620.0)  # court surface beside the tennis player
# a photo of the built-in suite whose one person the 1.1 x square misses
RETRIED = Path(__file__).parents[1] / "recon" / "inputs" / "coco_persons" / "000000004765"


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def _person(stem: str, path: Path | None = None):
    from recon.inputs.detections_yolo import read_yolo_txt
    from recon.inputs.photo import load_photo

    path = path or DATA / f"coco_{stem}"
    photo = load_photo(path.with_suffix(".jpg"))
    found, _ = read_yolo_txt(path.with_suffix(".txt"), photo.image.shape[:2], None,
                             coco_ids="90")
    (person,) = [d for d in found if d.name == "person"]
    return photo, person


def _box_mask(person) -> np.ndarray:
    """The mask GrabCut falls back to when it finds no foreground: the whole box."""
    mask = np.zeros_like(person.mask)
    x0, y0, x1, y1 = (round(v) for v in person.bbox)
    mask[y0:y1, x0:x1] = True
    return mask


@pytest.fixture(scope="module")
def pose():
    """The landmark graph, started once for the module."""
    from recon.inputs.blazepose import BlazePose

    with BlazePose() as graph:
        yield graph


@pytest.fixture(scope="module")
def results(body_model, pose):
    """Per photo: the photo, COCO's person, BlazePose's landmarks and the people of both
    initialisers. The tennis player comes with COCO's mask and a background box beside
    them; the motorcyclist as a box-only detection whose mask is the box."""
    from recon.inputs.prepare_people import blazepose_people, silhouette_people

    out = {}
    for stem in PHOTOS:
        photo, person = _person(stem)
        if stem == PHOTOS[0]:
            background = np.zeros_like(person.mask)
            x0, y0, x1, y1 = map(int, BACKGROUND)
            background[y0:y1, x0:x1] = True
            persons = [(person.mask, person.bbox, 0.9), (background, BACKGROUND, 0.8)]
            from_box = [False, False]
        else:
            persons, from_box = [(_box_mask(person), person.bbox, 0.9)], [True]
        marks = pose.detect(photo.image, [box for _, box, _ in persons])
        ours = blazepose_people(photo.image, persons, from_box, photo.camera)
        theirs = silhouette_people([(person.mask, person.bbox, 0.9)], photo.camera)
        out[stem] = photo, person, marks, ours, theirs
    return out


@pytest.fixture(scope="module")
def retried(pose):
    """The person the 1.1 x square misses: COCO's person, the 1.1 x try, the tries in turn."""
    photo, person = _person(RETRIED.name, RETRIED)
    return (person, pose.detect(photo.image, [person.bbox]),
            pose.detect_with_retries(photo.image, [person.bbox]))


def test_the_landmarks_lie_on_the_person(results):
    for _, person, marks, _, _ in results.values():
        x0, y0, x1, y1 = person.bbox
        pad = 0.03 * max(x1 - x0, y1 - y0)  # the far foot's toe may poke out of COCO's box
        u, v = marks[0].image.T
        assert ((u >= x0 - pad) & (u <= x1 + pad) & (v >= y0 - pad) & (v <= y1 + pad)).all()
        assert marks[0].visibility.shape == (33,) and marks[0].world.shape == (33, 3)
        assert _iou(marks[0].mask > 0.5, person.mask) > 0.75


def test_the_standing_player_has_the_nose_above_the_ankles(results):
    _, person, marks, _, _ = results[PHOTOS[0]]
    image, world = marks[0].image, marks[0].world
    assert image[0, 1] < min(image[27, 1], image[28, 1]) - 0.6 * (person.bbox[3] - person.bbox[1])
    assert world[0, 1] < min(world[27, 1], world[28, 1]) - 1.0  # metres, y down
    assert np.abs(world[23:25].mean(axis=0)).max() < 0.02  # origin between the hips


def test_the_fitted_anny_overlaps_cocos_mask_better_than_the_silhouette_fit(results,
                                                                               body_model):
    from recon.inputs.silhouette_init import draw_human

    for stem, (photo, person, _, ours, theirs) in results.items():
        human, other = ours[0][0], theirs[0][0]
        assert human.extra["init"] == "blazepose" and ours[2]["people"][0]["source"] == \
            "blazepose"
        assert human.bbox == person.bbox and human.id == "h0"
        iou = _iou(draw_human(body_model, human, photo.camera), person.mask)
        iou_silhouette = _iou(draw_human(body_model, other, photo.camera), person.mask)
        assert iou > 0.5 and iou > iou_silhouette + 0.02, (stem, iou, iou_silhouette)
        assert 1.45 <= human.extra["standing_height_m"] <= 2.0
        assert human.extra["fit_rmse_m"] < 0.05 and human.extra["fit_rmse_px"] < 8.0
        depth = photo.camera.f / human.camera.sigma
        assert 2.0 < depth < 6.0  # a person filling half of a 640 px frame at f = 640 px


def test_placed_against_cocos_mask_the_fit_beats_its_start_and_the_silhouette_fit(
        results, body_model):
    from recon.inputs.silhouette_init import draw_human

    photo, person, _, (humans, _, record, _), (others, _, _) = results[PHOTOS[0]]
    refit = humans[0].extra["mask_refit"]
    assert refit["kept"] and record["mask_refits"] == 1
    assert record["people"][0]["mask_refit"] == refit
    iou = _iou(draw_human(body_model, humans[0], photo.camera), person.mask)
    silhouette = _iou(draw_human(body_model, others[0], photo.camera), person.mask)
    assert iou == pytest.approx(refit["iou_after"], abs=1e-4)
    assert iou > refit["iou_before"] + 0.01 and iou > silhouette + 0.03, (refit, silhouette)
    assert abs(refit["yaw_deg"]) <= 30 and 2.0 < refit["depth_m"] < 6.0


def test_a_placement_that_would_lower_the_iou_is_not_kept(results, body_model):
    from recon.inputs.blazepose_refine import refine_to_mask
    from recon.inputs.silhouette_init import draw_human

    photo, _, _, (humans, *_), _ = results[PHOTOS[0]]
    exact = draw_human(body_model, humans[0], photo.camera)  # the fit's own silhouette
    out = refine_to_mask(body_model, humans[0], exact, photo.camera)
    assert out.iou_before == 1.0 and out.iou_after < 1.0  # the search moved, and lost
    assert not out.kept and out.human.extra["mask_refit"]["kept"] is False
    assert (out.human.camera, out.human.rotation) == (humans[0].camera, humans[0].rotation)


def test_the_1_25_square_finds_the_person_the_1_1_square_misses(retried):
    person, first, (marks, scales) = retried
    assert first == [None] and scales == [1.25]
    settings = BlazePoseSettings()
    region = person_region(person.bbox, person.mask.shape, person.mask, settings)
    assert share_inside(marks[0], region, settings) == 1.0
    assert implausible(marks[0], settings, region) is None


def test_landmarks_off_the_persons_own_region_are_a_neighbours(results):
    photo, person, marks, _, _ = results[PHOTOS[0]]
    settings = BlazePoseSettings()
    own = person_region(person.bbox, person.mask.shape, person.mask, settings)
    assert implausible(marks[0], settings, own) is None
    elsewhere = person_region(BACKGROUND, person.mask.shape, None, settings)
    assert implausible(marks[0], settings, elsewhere) == \
        "0 % of the visible landmarks on the person (< 90 %)"
    # landmarks beyond the photo's border (a person it cuts) do not count
    beyond = marks[0].image.copy()
    beyond[list(BODY_LANDMARKS[:6])] += (photo.camera.width, 0.0)
    assert share_inside(replace(marks[0], image=beyond), own, settings) == 1.0


def test_a_box_of_background_falls_back_to_the_silhouette_fit(results):
    _, _, marks, (humans, body, record, masks), _ = results[PHOTOS[0]]
    assert marks[1] is None
    assert body == "anny" and [h.id for h in humans] == ["h0", "h1"]
    assert record["source"] == "blazepose" and record["quality"] == "mixed"
    assert record["counts"] == {"blazepose": 1, "silhouette": 1}
    fallback = record["people"][1]
    assert fallback["source"] == "silhouette"
    assert fallback["fallback"] == "no person found in the box"
    assert humans[1].extra["init"] == "silhouette" and humans[1].bbox == BACKGROUND
    assert masks == [None, None]  # the detector's masks stay: they were not from boxes


def test_a_box_only_persons_grabcut_mask_gives_way_to_blazeposes(results):
    _, person, _, (_, _, record, masks), _ = results[PHOTOS[1]]
    assert record["masks_from_blazepose"] == 1 and record["people"][0]["mask"] == "blazepose"
    box_mask = _box_mask(person)
    assert _iou(masks[0], person.mask) > 0.75 > _iou(box_mask, person.mask)
    assert not (masks[0] & ~box_mask).any()


def _marks(results):
    return results[PHOTOS[0]][2][0]


def test_implausible_landmarks_are_named(results):
    good = _marks(results)
    settings = BlazePoseSettings()
    assert implausible(good, settings) is None
    assert implausible(None, settings) == "no person found in the box"
    flipped = replace(good, world=good.world * [1, -1, 1])
    assert implausible(flipped, settings) == "ankles above the nose"
    long_arm = good.world.copy()
    long_arm[15] = long_arm[13] + [0.0, 0.6, 0.0]  # left wrist 60 cm from the elbow
    assert implausible(replace(good, world=long_arm), settings).startswith("left forearm 0.60")
    hidden = good.visibility.copy()
    hidden[list(BODY_LANDMARKS[:8])] = 0.1  # the nose, shoulders, elbows, wrists and a hip
    hidden[list(BODY_LANDMARKS[8:])] = 0.9  # the other hip, the knees and ankles
    assert implausible(replace(good, visibility=hidden), settings) == \
        "5 of 13 body landmarks visible (< 6)"


def test_the_translation_puts_the_world_landmarks_on_their_pixels():
    rng = np.random.default_rng(3)
    camera = Camera(f=700.0, cx=320.0, cy=240.0, width=640, height=480)
    world = rng.normal(0, 0.4, (26, 3))
    truth = np.array([0.4, -0.2, 5.0])
    pts = world + truth
    pix = camera.f * pts[:, :2] / pts[:, 2:] + (camera.cx, camera.cy)
    weight = rng.uniform(0.1, 1.0, 26)
    np.testing.assert_allclose(solve_translation(world, pix, weight, camera), truth, atol=1e-9)


def test_without_mediapipe_the_error_says_how_to_install_it(monkeypatch):
    from recon.inputs.blazepose import BlazePose

    monkeypatch.setitem(sys.modules, "mediapipe", None)
    with pytest.raises(ReconError, match=r"mediapipe is not installed.*--no-deps mediapipe="
                       r"=0\.10\.21.*--person-init silhouette"):
        BlazePose()
