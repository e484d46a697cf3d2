"""Distractor objects: valid meshes outside the eight categories, painted so that the
colour-key segmenter never returns them as instances."""

from __future__ import annotations

import re

import numpy as np
import pytest

from recon.categories import OBJECT_CATEGORIES, category_rgb
from recon.data import paint
from recon.data.distractors import DISTRACTOR_CATEGORIES, HELD, SIZES, draw_distractor
from recon.data.object_families import draw_object
from recon.errors import ReconError
from recon.perception.colour_key import NO_KEY, ColourKeySegmenter
from recon.render import shade
from recon.scene import Camera


@pytest.mark.parametrize("category", DISTRACTOR_CATEGORIES)
def test_distractors_are_valid_meshes_outside_the_eight(category):
    assert category not in OBJECT_CATEGORIES
    for seed in range(3):
        ex = draw_distractor(np.random.default_rng(seed), category)
        mesh = ex.to_trimesh()
        assert mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0
        assert ex.category == category
        assert re.fullmatch(rf"{category}/d-[0-9a-f]{{8}}", ex.name)
        assert set(ex.parts) == ({"body", "handle"} if category in HELD else {"body"})
        bounds = SIZES[category]
        assert bounds.low - 1e-6 <= ex.longest_dimension <= bounds.high + 1e-6
        assert ex.ground_y == pytest.approx(float(ex.vertices[:, 1].max()))


def test_drawn_category_is_one_of_the_distractors_and_unknown_is_an_error():
    drawn = {draw_distractor(np.random.default_rng(s)).category for s in range(30)}
    assert drawn <= set(DISTRACTOR_CATEGORIES) and len(drawn) >= 5
    with pytest.raises(ReconError, match="category.*'bicycle'"):
        draw_distractor(np.random.default_rng(0), "bicycle")


@pytest.mark.parametrize("category", DISTRACTOR_CATEGORIES)
def test_distractor_colour_keys_to_nothing(category):
    """A patch of the distractor's paint, from deep shadow to full light, is foreground but
    neither a palette key nor skin."""
    segmenter = ColourKeySegmenter()
    rgb = np.array(category_rgb(category), np.float64)
    brightness = np.linspace(0.35, 1.0, 32)
    image = np.clip(rgb[None, None] * brightness[None, :, None], 0, 255)
    image = np.repeat(image, 8, axis=0).astype(np.uint8)
    key, skin, foreground = segmenter.classify(image)
    assert (key == NO_KEY).all() and not skin.any() and foreground.all()


def test_rendered_distractors_are_not_detected():
    """A drawn bicycle among distractors, painted and shaded as the generator does: the
    colour key returns bicycle pixels and nothing else."""
    cam = Camera(f=400.0, cx=200.0, cy=150.0, width=400, height=300)
    rng = np.random.default_rng(4)
    bike = draw_object("bicycle", rng)
    ground = 1.0  # camera height above the ground, metres
    actors = [("bicycle", np.asarray(bike.vertices, np.float64) + [0.0, ground - bike.ground_y,
                                                                    6.0], bike.faces)]
    for category, x in zip(DISTRACTOR_CATEGORIES, np.linspace(-2.1, 2.1, 7), strict=True):
        ex = draw_distractor(rng, category)
        place = [x, ground - ex.ground_y, 4.0 if abs(x) < 1.0 else 5.0]
        actors.append((category, np.asarray(ex.vertices, np.float64) + place, ex.faces))
    colours = [paint.face_colours("object", c, 0, len(f), None) for c, _, f in actors]
    background = paint.background(rng, cam, 0.0)
    shaded = shade([v for _, v, _ in actors], [f for _, _, f in actors], cam, colours,
                   background=background, return_ids=True)
    image = paint.texture_noise(rng, shaded.image, shaded.instance)
    visible = shaded.visible_masks(len(actors))
    assert all(m.sum() > 40 for m in visible), visible.sum((1, 2))  # all in the picture
    found = ColourKeySegmenter().detect(image)
    # (the thin stem may leave the handlebar a separate bicycle piece: not our concern here)
    assert found and {d.category for d in found} == {"bicycle"}
    detected = np.any([d.mask for d in found], axis=0)
    assert (detected & visible[1:].any(0)).sum() < 0.02 * detected.sum()
    assert (detected & visible[0]).sum() > 0.9 * detected.sum()
